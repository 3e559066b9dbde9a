"""Population diversity: right on known populations, recorded in every
generation, in the result's JSON, the progress report and line, and an
older checkpoint's history without it still resumes."""

import json

import numpy as np
import pytest
from aga_helpers import deterministic, small

from studio.cli.optimize_cmd import ProgressLine
from studio.optimize import RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem
from studio.optimize.checkpoint import checkpoint_checksum
from studio.optimize.diversity import UNIFORM_SPREAD, box_normalised, population_diversity


def test_copies_have_no_spread_and_one_design():
    xs = [(0.2, -3.0, 7.0)] * 5
    assert population_diversity(xs, (0, -5, 0), (1, 5, 10)) == (0.0, 1)


def test_opposite_corners_are_half_a_box_from_their_centroid():
    # normalised (0, 0) and (1, 1): each sqrt(1/2) from (1/2, 1/2), over sqrt(2)
    spread, distinct = population_diversity([(-1.0, 10.0), (1.0, 30.0)], (-1, 10), (1, 30))
    assert spread == pytest.approx(0.5, rel=1e-15)
    assert distinct == 2


def test_the_box_sets_the_scale_not_the_units():
    """A variable in mm and one in [0.05, 1] weigh alike; a fixed one is ignored."""
    a = population_diversity([(0.0, 0.05), (40.0, 1.0)], (0.0, 0.05), (40.0, 1.0))
    b = population_diversity([(0.0, 0.0), (1.0, 1.0)], (0.0, 0.0), (1.0, 1.0))
    assert a == pytest.approx(b)
    z = box_normalised([(3.0, 2.0)], (3.0, 0.0), (3.0, 4.0))
    assert z.tolist() == [[0.0, 0.5]]


def test_a_uniform_draw_has_the_uniform_spread():
    rng = np.random.default_rng(0)
    xs = rng.uniform(-2.0, 5.0, size=(4000, 64))
    spread, distinct = population_diversity(xs, np.full(64, -2.0), np.full(64, 5.0))
    assert spread == pytest.approx(UNIFORM_SPREAD, rel=0.01)
    assert distinct == 4000


def test_distinct_counts_exact_values():
    xs = [(0.1, 0.2), (0.1, 0.2), (0.1, 0.2 + 1e-12), (0.3, 0.2)]
    assert population_diversity(xs, (0, 0), (1, 1))[1] == 3


def test_every_generation_records_its_diversity_and_the_aga_collapse_shows():
    problem = AnalyticProblem(n=30, kind="sphere")
    reports = []
    result = run(problem, small(population=30, generations=12), RunState(reports.append))
    first, last = result.history[0], result.history[-1]
    # the initial population is a uniform draw of distinct designs
    assert first.distinct == 30
    assert first.diversity == pytest.approx(UNIFORM_SPREAD, rel=0.1)
    # the adaptive scheme fills the population with copies of its best (many
    # still distinct: a mutation moves one gene in n, hence the spread)
    assert last.diversity < 0.05 * first.diversity
    assert 1 <= last.distinct <= 30
    assert [r.diversity for r in reports] == [rec.diversity for rec in result.history]
    assert [r.distinct for r in reports] == [rec.distinct for rec in result.history]
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert data["history"][5]["diversity"] == result.history[5].diversity
    assert data["history"][5]["distinct"] == result.history[5].distinct
    assert data["history"][5]["sigma"] is None  # the AGA has no step size
    assert "diversity " in ProgressLine.text(reports[-1])
    assert f"({last.distinct} distinct)" in ProgressLine.text(reports[-1])


def test_a_checkpoint_written_before_diversity_was_recorded_resumes(tmp_path, rastrigin):
    straight = run(rastrigin, small(generations=4))
    path = tmp_path / "old.ckpt"
    run(rastrigin, small(generations=2, checkpoint=str(path)))
    data = json.loads(path.read_text())
    for rec in data["history"]:  # as an older studio wrote them
        for key in ("diversity", "distinct", "sigma", "restarts"):
            del rec[key]
    data["checksum"] = checkpoint_checksum(data)
    path.write_text(json.dumps(data))
    assert load_checkpoint(path).history[0].diversity is None
    resumed = run(rastrigin, small(generations=4), resume=str(path))
    assert resumed.history[1].diversity is None  # the old records stay as they were
    new = deterministic(resumed.history[3:])
    assert new == deterministic(straight.history[3:])
