"""``studio bench optimize --case arch`` (issue 13): the sliced arch of eq. 25
with its width variables, and ``--save-best`` writing a project file that
re-solves to the benchmark's best delta-bar."""

import json

import pytest

from studio.assembly.simulate import simulate
from studio.cli import main
from studio.design.document import read_project


def test_arch_case_runs_the_sliced_problem_and_saves_a_best_that_re_solves(tmp_path):
    out, best = tmp_path / "bench.json", tmp_path / "best.project.json"
    argv = ["bench", "optimize", "--case", "arch", "--generations", "0", "--population", "3",
            "--workers", "1", "--elements", "16", "--quiet", "--json", str(out),
            "--save-best", str(best)]
    assert main(argv) == 0
    figures = json.loads(out.read_text())
    assert figures["case"] == "arch" and figures["surface"] == "arch"
    assert figures["widths"] is True and figures["generations"] == 0
    # 7 slices and the connector: slice point variables and the connector's widths
    names = figures["best_x_names"]
    assert any(n.startswith("S1.") for n in names) and any(n.endswith(".w1") for n in names)
    assert figures["best_delta"] is not None and figures["saved_best"] == str(best)
    doc = read_project(best)
    assert doc.design.strategy == "sliced"
    assert simulate(doc).errors.delta == pytest.approx(figures["best_delta"], abs=1e-9)


def test_save_best_to_a_bad_path_is_refused_before_the_run(tmp_path, capsys):
    argv = ["bench", "optimize", "--case", "arch", "--generations", "0", "--population", "3",
            "--workers", "1", "--quiet", "--save-best", str(tmp_path / "no" / "such" / "x.json")]
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert "--save-best" in err and "Traceback" not in err
