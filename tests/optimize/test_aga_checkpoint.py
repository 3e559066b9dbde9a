"""Checkpoints: written every generation, atomically; resume is exact."""

import pytest
from aga_helpers import deterministic, small

from studio.optimize import load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem


def test_resume_continues_exactly(tmp_path, rastrigin):
    straight = run(rastrigin, small(generations=6))

    ckpt = tmp_path / "run.ckpt"
    first = run(rastrigin, small(generations=3, checkpoint=str(ckpt)))
    assert load_checkpoint(ckpt).generation == 3
    resumed = run(rastrigin, small(generations=6, checkpoint=str(ckpt)), resume=str(ckpt))

    assert deterministic(first.history) == deterministic(straight.history[:4])
    assert deterministic(resumed.history) == deterministic(straight.history)
    assert resumed.best_x == straight.best_x
    assert resumed.evaluations == straight.evaluations
    assert load_checkpoint(ckpt).generation == 6
    # wall time accumulates over the two parts
    assert resumed.wall_time >= first.wall_time


def test_resume_takes_the_search_settings_from_the_checkpoint(tmp_path, rastrigin):
    straight = run(rastrigin, small(generations=4))
    ckpt = tmp_path / "run.ckpt"
    run(rastrigin, small(generations=2, checkpoint=str(ckpt)))
    # a different seed and population on the command line do not fork the run
    resumed = run(rastrigin, small(generations=4, seed=99, population=30), resume=str(ckpt))
    assert deterministic(resumed.history) == deterministic(straight.history)
    assert resumed.settings["seed"] == 7


def test_checkpoint_every_generation_leaves_no_temp_files(tmp_path, rastrigin):
    ckpt = tmp_path / "sub" / "run.ckpt"
    seen = []

    class Watch:
        def report(self, progress):
            seen.append(load_checkpoint(ckpt).generation)

        def cancelled(self):
            return False

        def paused(self):
            return False

    run(rastrigin, small(generations=3, checkpoint=str(ckpt)), Watch())
    assert seen == [0, 1, 2, 3]
    assert [p.name for p in ckpt.parent.iterdir()] == ["run.ckpt"]
    ck = load_checkpoint(ckpt)
    assert len(ck.population) == 16
    assert len(ck.cache) == ck.counters["evaluations"]


def test_resume_refuses_another_problem(tmp_path, rastrigin):
    ckpt = tmp_path / "run.ckpt"
    run(rastrigin, small(generations=1, checkpoint=str(ckpt)))
    with pytest.raises(ValueError, match="checkpoint is for"):
        run(AnalyticProblem(n=2), small(generations=2), resume=str(ckpt))


def test_not_a_checkpoint(tmp_path):
    import pickle

    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(pickle.dumps({"hello": 1}))
    with pytest.raises(ValueError, match="not a studio optimizer checkpoint"):
        load_checkpoint(bad)
