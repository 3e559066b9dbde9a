"""Run sizes are bounded, so a typo cannot start a billion evaluations or a
hundred thousand worker processes; each refusal is one line naming the option."""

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
