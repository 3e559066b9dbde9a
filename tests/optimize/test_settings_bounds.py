"""Run sizes are bounded, so a typo cannot start a billion evaluations or a
hundred thousand worker processes; each refusal is one line naming the option."""

import os
import time

import pytest

from studio.cli import main
from studio.optimize import AGASettings


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["--population", "1000000000"], "population must be at most 10000, got 1000000000"),
        (["--generations", "1000000000"], "generations must be at most 100000, got 1000000000"),
        (["--workers", "100000"], "workers must be at most 256, got 100000"),
        (["--workers", "0"], "workers must be >= 1"),
        (["--population", "1"], "population must be at least 2"),
        (["--generations", "-1"], "generations must be >= 0"),
    ],
)
@pytest.mark.parametrize("command", [["optimize", "hemisphere"], ["bench", "optimize"]])
def test_run_sizes_are_bounded(capsys, command, argv, expect):
    t0 = time.perf_counter()
    assert main([*command, "--quiet", *argv]) == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.endswith(expect), err


def test_the_api_refuses_the_same(tmp_path):
    with pytest.raises(ValueError, match="refine_budget"):
        AGASettings(refine_budget=-1)
    with pytest.raises(ValueError, match="chunk must be >= 1"):
        AGASettings(chunk=0)
    assert AGASettings(population=10_000, generations=100_000, workers=256).population == 10_000


def test_bench_solve_repeat_is_bounded(capsys):
    assert main(["bench", "solve", "--repeat", "100000"]) == 2
    assert capsys.readouterr().err.strip() == (
        "studio bench: --repeat must be in [1, 1000], got 100000")


@pytest.mark.parametrize(
    "make, option, expect",
    [
        (lambda d: "", "--json", "the --json output path is empty"),
        (lambda d: "", "--checkpoint", "the --checkpoint output path is empty"),
        (lambda d: (os.mkfifo(d / "p"), d / "p")[1], "--json", "is a FIFO (named pipe)"),
        (lambda d: "/dev/null", "--checkpoint", "it is a device, not a regular file"),
        (lambda d: d, "--checkpoint", "it is a folder, not a regular file"),
        (lambda d: d / "none" / "out.json", "--json", "no folder"),
    ],
)
def test_output_paths_are_refused_before_the_run(tmp_path, capsys, make, option, expect):
    """A result or checkpoint the run could not write is refused before any evaluation."""
    target = str(make(tmp_path))
    t0 = time.perf_counter()
    assert main(["optimize", "hemisphere", "--quiet", "--workers", "1", option, target]) == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("studio optimize: ") and expect in err, err


@pytest.mark.parametrize(
    "field, value, expect",
    [
        ("k1", "x", "k1 has the wrong type or value: 'x'"),
        ("k3", None, "k3 has the wrong type or value: None"),
        ("eta_mutation", -1e308, "eta_mutation must be in (0, 1000], got -1e+308"),
        ("pm_floor", float("nan"), "pm_floor has the wrong type or value: nan"),
        ("seed", {}, "seed has the wrong type or value: {}"),
        ("population", 50.0, "population has the wrong type or value: 50.0"),
        ("refine", 1, "refine has the wrong type or value: 1"),
        ("workers", "2", "workers has the wrong type or value: '2'"),
        ("k2", 1.5, "k2 must be in [0, 1], got 1.5"),
    ],
)
def test_settings_of_the_wrong_type_are_refused(field, value, expect):
    """Settings also come from checkpoint files: a wrong type is refused by name
    here instead of failing deep inside the run."""
    with pytest.raises(ValueError) as err:
        AGASettings(**{field: value})
    assert str(err.value) == expect
