"""CMA-ES on the run's protocol: deterministic, bounded, one report a
generation, cancel and exact resume, failures ranked last, and better than
the AGA with many variables on the same budget."""

import json
import math
import statistics

import numpy as np
import pytest
from aga_helpers import RecordingMap, deterministic, small

from studio.cli import main
from studio.optimize import RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem
from studio.optimize.checkpoint import CheckpointError, checkpoint_checksum
from studio.optimize.cmaes import reflect


def cma(**kw):
    return small(method="cmaes", **kw)


def shifted(n: int, kind: str, **kw) -> AnalyticProblem:
    """A test function whose optimum is off the box centre, every variable differently."""
    return AnalyticProblem(n=n, kind=kind, centre=tuple(0.5 * math.sin(i + 1) for i in range(n)),
                           **kw)


def test_reflection_folds_into_the_box():
    u = np.array([-0.25, 0.0, 0.3, 1.0, 1.25, 2.5, -1.75])
    assert reflect(u).tolist() == pytest.approx([0.25, 0.0, 0.3, 1.0, 0.75, 0.5, 0.25])


def test_same_seed_same_history_whatever_the_workers(rastrigin):
    serial = run(rastrigin, cma())
    again = run(rastrigin, cma())
    pooled = run(rastrigin, cma(workers=2))
    assert deterministic(again.history) == deterministic(serial.history)
    assert deterministic(pooled.history) == deterministic(serial.history)
    assert serial.best_x == pooled.best_x
    other = run(rastrigin, cma(seed=8))
    assert deterministic(other.history) != deterministic(serial.history)


def test_generation_zero_is_the_aga_s_and_every_generation_is_reported(rastrigin):
    aga = run(rastrigin, small(generations=0))
    reports = []
    result = run(rastrigin, cma(generations=5), RunState(reports.append))
    assert result.history[0].best_x == aga.history[0].best_x
    assert [r.generation for r in reports] == [0, 1, 2, 3, 4, 5]
    evals = [rec.evaluations for rec in result.history]
    # a generation is population samples, each new unless it repeats a design
    assert all(0 < b - a <= 16 for a, b in zip(evals, evals[1:], strict=False))
    assert all(rec.sigma is not None and rec.sigma > 0 for rec in result.history)
    assert result.settings["method"] == "cmaes"


def test_every_evaluated_design_is_in_the_box_and_repaired():
    # the optimum lies outside the box and outside the disc of the first two
    problem = AnalyticProblem(n=4, kind="sphere", centre=(0.9, 0.9, 1.5, -0.3), disc=0.5)
    recorder = RecordingMap()
    result = run(problem, cma(population=12, generations=25), map_fn=recorder)
    xs = np.array(recorder.designs)
    assert xs.min() >= -1.0 and xs.max() <= 1.0
    assert np.hypot(xs[:, 0], xs[:, 1]).max() <= 0.5 * (1 + 1e-12)
    assert result.failures == 0
    # it finds the face x2 = 1 and the disc's nearest point to (0.9, 0.9)
    assert result.best_x[2] == pytest.approx(1.0, abs=0.02)
    assert np.hypot(*result.best_x[:2]) == pytest.approx(0.5, abs=0.02)


def test_failures_are_ranked_last_and_do_not_derail_the_search():
    """A failing region beside the optimum: the run goes on, its best succeeds
    and sits at the region's edge, where the failures start."""
    problem = AnalyticProblem(n=6, kind="sphere", centre=(0.6, 0.1, -0.2, 0.3, 0.0, 0.4),
                              fail_above=0.3)
    result = run(problem, cma(population=16, generations=40))
    assert result.failures > 0
    assert result.best_evaluation.ok
    assert 0.25 < result.best_x[0] <= 0.3
    bests = [rec.best for rec in result.history]
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:], strict=False))
    assert bests[-1] < 0.05 * bests[0]


def test_cancel_then_resume_continues_exactly(tmp_path, rastrigin):
    straight = run(rastrigin, cma(generations=6))
    ckpt = tmp_path / "cma.ckpt"
    state = RunState()
    state.add_callback(lambda r: r.generation == 3 and state.request_cancel())
    part = run(rastrigin, cma(generations=6, checkpoint=str(ckpt)), state)
    assert part.cancelled and part.generations_done == 3
    ck = load_checkpoint(ckpt)
    assert ck.generation == 3 and set(ck.strategy) >= {"centroid", "sigma", "C", "pc", "ps"}
    # a resume takes the method from the checkpoint, whatever it is asked
    resumed = run(rastrigin, small(generations=6), resume=str(ckpt))
    assert resumed.settings["method"] == "cmaes"
    assert deterministic(resumed.history) == deterministic(straight.history)
    assert resumed.best_x == straight.best_x


@pytest.mark.parametrize(
    "edit, expect",
    [
        (lambda d: d.pop("strategy"), "strategy is missing (a CMA-ES run)"),
        (lambda d: d["strategy"].update(sigma=-1.0), "strategy.sigma must be a positive number"),
        (lambda d: d["strategy"]["C"].pop(), "strategy.C must be a list of 3 rows"),
        (lambda d: d["strategy"]["centroid"].append(0.0),
         "strategy.centroid must be a list of 3 numbers"),
        (lambda d: d["strategy"]["pc"].__setitem__(0, float("nan")), "strategy.pc must be finite"),
        (lambda d: d["strategy"].update(update_count="2"), "strategy.update_count has the wrong"),
        # found by editing every leaf of the strategy: these reached numpy's eigh or overflowed
        (lambda d: d["strategy"]["C"][1].__setitem__(1, -1.0),
         "strategy.C is not a symmetric positive definite matrix"),
        (lambda d: d["strategy"]["C"][2].__setitem__(0, 1e308),
         "strategy.C is not a symmetric positive definite matrix"),
        (lambda d: d["strategy"].update(sigma=1e308), "strategy.sigma must be a positive number"),
        (lambda d: d["strategy"]["centroid"].__setitem__(1, 1e300),
         "strategy.centroid lies more than 1e6 boxes away"),
    ],
)
def test_a_damaged_cma_checkpoint_is_one_clear_error(tmp_path, rastrigin, edit, expect):
    path = tmp_path / "cma.ckpt"
    run(rastrigin, cma(generations=2, checkpoint=str(path)))
    data = json.loads(path.read_text())
    edit(data)
    data["checksum"] = checkpoint_checksum(data)
    path.write_text(json.dumps(data, allow_nan=True))
    with pytest.raises(CheckpointError) as err:
        run(rastrigin, cma(generations=3), resume=str(path))
    assert expect in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("kind", ["sphere", "rastrigin"])
def test_cmaes_beats_the_aga_with_30_variables_on_the_same_budget(kind):
    """20 x 30 generations, five seeds: every CMA-ES run ends better than every
    AGA run, the median by more than half (measured: sphere 0.052 against
    0.275, Rastrigin-like 0.147 against 0.321). Per generation, the budget a
    user sets; per evaluation the AGA's clones are free and the picture is
    more mixed (docs/optimizer.md, "AGA or CMA-ES: measured")."""
    problem = shifted(30, kind)
    seeds = (1, 2, 3, 4, 5)
    aga = [run(problem, small(population=20, generations=30, seed=s)).best_fitness
           for s in seeds]
    es = [run(problem, cma(population=20, generations=30, seed=s)).best_fitness for s in seeds]
    assert max(es) < min(aga)
    assert statistics.median(es) < 0.6 * statistics.median(aga)


def test_restarts_keep_the_elite_and_are_exact_on_resume(tmp_path):
    problem = shifted(30, "sphere")
    settings = dict(population=20, restart_diversity=0.01)
    straight = run(problem, small(**settings, generations=30))
    restarts = [rec.restarts for rec in straight.history]
    assert restarts[-1] >= 2  # the AGA collapses within a few generations, again and again
    bests = [rec.best for rec in straight.history]
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:], strict=False))
    # the generation after a restart is the elite plus a fresh cloud: spread up
    g = restarts.index(1)
    assert straight.history[g].diversity > 0.01 > straight.history[g - 1].diversity
    # stopped just before a restart: the resumed run restarts from the history
    ckpt = tmp_path / "r.ckpt"
    run(problem, small(**settings, generations=g - 1, checkpoint=str(ckpt)))
    resumed = run(problem, small(**settings, generations=30), resume=str(ckpt))
    assert deterministic(resumed.history) == deterministic(straight.history)
    # CMA-ES converges on three variables; its restart starts a new distribution
    es = run(AnalyticProblem(n=3), cma(population=12, generations=60, restart_diversity=1e-3))
    assert es.history[-1].restarts >= 1
    g = [rec.restarts for rec in es.history].index(1)
    assert es.history[g].sigma == pytest.approx(0.1)  # restart_spread


def test_cli_method_flag(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["optimize", "hemisphere", "--method", "cmaes", "--generations", "1",
                 "--population", "4", "--workers", "1", "--elements", "10", "--quiet",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["settings"]["method"] == "cmaes"
    assert data["history"][1]["sigma"] > 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["optimize", "hemisphere", "--method", "de", "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--method" in err and "'de'" in err


def test_bench_optimize_method_flag(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "optimize", "--method", "cmaes", "--generations", "1",
                 "--population", "4", "--workers", "1", "--elements", "10", "--quiet",
                 "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["method"] == "cmaes"
    assert len(figures["best_per_generation"]) == len(figures["diversity_per_generation"]) == 2
    assert "(cmaes)" in capsys.readouterr().out
