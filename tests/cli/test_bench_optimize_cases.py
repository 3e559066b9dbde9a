"""``studio bench optimize --case framework`` and ``--phases``: the named
framework case runs the 8-ribbon eq. 22 problem with its width variables, and
the phase split adds up to what one evaluation costs."""

import json

from studio.cli import main


def test_framework_case_runs_the_caged_problem_with_widths(tmp_path, capsys):
    out = tmp_path / "bench.json"
    argv = ["bench", "optimize", "--case", "framework", "--generations", "1", "--population", "4",
            "--workers", "1", "--elements", "12", "--phases", "2", "--quiet", "--json", str(out)]
    assert main(argv) == 0
    figures = json.loads(out.read_text())
    assert figures["case"] == "framework" and figures["surface"] == "ellipsoid"
    assert figures["widths"] is True and figures["generations"] == 1
    # the eq. 22 framework's variables: cutting-line points and a width per ribbon orbit
    assert any(name.endswith(".w1") for name in figures["best_x_names"])
    ph = figures["phases"]
    assert ph["evaluations"] == 2 and ph["refused"] <= 2
    if ph["refused"] < 2:
        assert ph["build"] > 0 and ph["solve"] > 0
    assert "one evaluation" in capsys.readouterr().out


def test_case_defaults_give_way_to_explicit_options(tmp_path):
    out = tmp_path / "bench.json"
    argv = ["bench", "optimize", "--case", "framework", "--surface", "hemisphere", "--no-widths",
            "--generations", "1", "--population", "4", "--workers", "1", "--elements", "12",
            "--quiet", "--json", str(out)]
    assert main(argv) == 0
    figures = json.loads(out.read_text())
    assert figures["surface"] == "hemisphere" and figures["widths"] is False
    assert figures["phases"] is None


def test_zero_generations_is_the_initial_population_only(tmp_path):
    out = tmp_path / "bench.json"
    argv = ["bench", "optimize", "--case", "framework", "--generations", "0", "--population", "4",
            "--workers", "1", "--elements", "12", "--quiet", "--json", str(out)]
    assert main(argv) == 0
    figures = json.loads(out.read_text())
    assert figures["generations"] == 0 and figures["evaluations"] <= 4
