"""Optimising a width profile (issue 12): its k controls are the width
variables, the closed form seeds the search and a short refinement from it
never ends worse (real central problem, small budgets)."""

import json

import numpy as np
import pytest

from studio.cli import main
from studio.design.errors import DesignError
from studio.optimize.design_problem import best_document, build_problem


def test_the_controls_are_variables_and_the_start_is_the_closed_form():
    problem = build_problem("hemisphere", width_profile="moment", controls=5, elements=20)
    assert problem.names == ("y_A", "z_A", "b0", "b1", "b2", "b3", "b4")
    d = problem.document.design
    assert d.widths is None and len(d.width_profile) == 5
    np.testing.assert_allclose(problem.start[2:], d.width_profile)
    assert np.all(problem.lower[2:] > 0.0) and np.all(problem.upper[2:] == 1.0)
    x = np.array([*problem.start[:2], 1.0, 0.9, 0.8, 0.7, 0.6])
    assert problem.design_at(x).width_profile == (1.0, 0.9, 0.8, 0.7, 0.6)
    assert problem.describe(x)["width_profile"] == [1.0, 0.9, 0.8, 0.7, 0.6]
    # a checkpoint of another k is another problem
    other = build_problem("hemisphere", width_profile="moment", controls=4, elements=20)
    assert problem.identity() != other.identity()
    assert problem.identity()["strategy"]["width_profile"] == "5 variables"


def test_the_closed_form_start_is_far_better_than_eq8():
    problem = build_problem("hemisphere", width_profile="moment", elements=60)
    plain = build_problem("hemisphere", elements=60)
    profiled = problem.evaluate(problem.start).fitness
    assert profiled < 0.002 < plain.evaluate(plain.start).fitness


def test_values_and_min_width_reach_the_design():
    problem = build_problem("drum", width_profile=(1.0, 0.5, 0.2), min_width=0.3, elements=20)
    d = problem.document.design
    assert d.width_profile == (1.0, 0.5, 0.2) and d.min_width == 0.3
    assert problem.names[2:] == ("b0", "b1", "b2")
    with pytest.raises(DesignError, match="width profile must be 'moment' or values"):
        build_problem("drum", width_profile="cosine")


def test_a_refinement_from_the_closed_form_saves_a_project_that_re_solves(tmp_path):
    out, best = tmp_path / "o.json", tmp_path / "best.project.json"
    argv = ["optimize", "drum", "--width-profile", "moment", "--profile-controls", "4",
            "--generations", "0", "--population", "2", "--refine", "--refine-budget", "6",
            "--workers", "1", "--elements", "20", "--quiet", "--json", str(out),
            "--save-best", str(best)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["names"][2:] == ["b0", "b1", "b2", "b3"]
    assert data["problem"]["width_profile"] == "moment"
    assert data["refined"]["evaluations"] <= 6
    # the closed form was the first design: the result is never worse than it
    start = build_problem("drum", width_profile="moment", controls=4, elements=20)
    assert data["best"]["evaluation"]["fitness"] <= start.evaluate(start.start).fitness + 1e-12
    saved = json.loads(best.read_text())["strategy"]
    assert len(saved["width_profile"]) == 4 and saved["widths"] is None
    assert data["solve"]["errors"]["delta"] == pytest.approx(data["best"]["evaluation"]["fitness"])
    doc = best_document(start, np.asarray(data["best"]["x"]))
    assert doc.design.width_profile == tuple(saved["width_profile"])


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--width-profile", "moment", "--widths"], "--width-profile and --widths are exclusive"),
        (["--profile-controls", "3"], "--profile-controls sets the control count"),
        (["--width-profile", "1,x"], "--width-profile must be 'moment' or numbers"),
    ],
)
def test_optimize_refusals(extra, message, capsys):
    argv = ["optimize", "drum", "--generations", "0", "--population", "2", "--workers", "1",
            "--elements", "12", "--quiet", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
