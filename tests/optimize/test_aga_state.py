"""Progress reports, cancel and pause, as a GUI thread or Ctrl-C drives them."""

import threading

import pytest
from aga_helpers import RecordingMap, deterministic, small

from studio.optimize import GenerationReport, RunState, load_checkpoint, run


def test_reports_every_generation(rastrigin):
    reports: list[GenerationReport] = []
    state = RunState(on_report=reports.append)
    result = run(rastrigin, small(generations=4), state)
    assert [r.generation for r in reports] == [0, 1, 2, 3, 4]
    assert [r.progress for r in reports] == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])
    last = reports[-1]
    assert last.best_fitness == result.history[-1].best == last.best_evaluation.fitness
    assert last.best_errors == result.best_evaluation.errors
    assert set(last.best_errors) >= {"delta_C", "delta_e3", "delta_e1", "delta_theta"}
    assert last.best_design == rastrigin.describe(last.best_x)
    assert last.evaluations == result.evaluations
    assert last.wall_time > 0
    assert state.last_report is last


def test_cancel_between_generations(tmp_path, rastrigin):
    ckpt = tmp_path / "run.ckpt"
    state = RunState()
    state.add_callback(lambda r: r.generation == 2 and state.request_cancel())
    result = run(rastrigin, small(generations=10, checkpoint=str(ckpt)), state)
    assert result.cancelled
    assert result.generations_done == 2
    assert load_checkpoint(ckpt).generation == 2
    assert result.best_x == result.history[-1].best_x


def test_cancel_within_a_generation(tmp_path, rastrigin):
    """Cancel is honoured between evaluation chunks: the half-done generation
    is dropped, the checkpoint stays at the last complete one, and resuming
    from it still gives the uninterrupted run."""
    straight = run(rastrigin, small(generations=5, chunk=1))
    evals = [rec.evaluations for rec in straight.history]
    # the first generation that needs at least two chunks (one design each)
    g = next(k for k in range(1, len(evals)) if evals[k] - evals[k - 1] >= 2)
    ckpt = tmp_path / "run.ckpt"
    state = RunState()

    def cancel_in_generation_g(n_calls):
        if n_calls == evals[g - 1] + 1:  # its first chunk
            state.request_cancel()

    recorder = RecordingMap(on_call=cancel_in_generation_g)
    settings = small(generations=5, chunk=1, checkpoint=str(ckpt))
    result = run(rastrigin, settings, state, map_fn=recorder)
    assert result.cancelled
    assert result.generations_done == g - 1
    assert len(recorder.calls) == evals[g - 1] + 1  # no chunk after the cancel
    assert load_checkpoint(ckpt).generation == g - 1

    resumed = run(rastrigin, small(generations=5, chunk=1), resume=str(ckpt))
    assert deterministic(resumed.history) == deterministic(straight.history)


def _run_in_thread(problem, settings, state):
    out = {}
    # a daemon, so a failing assertion cannot leave a paused run hanging pytest
    worker = threading.Thread(
        target=lambda: out.update(result=run(problem, settings, state)), daemon=True
    )
    worker.start()
    return worker, out


def test_pause_holds_the_run_and_resume_continues_it(rastrigin):
    straight = run(rastrigin, small(generations=5))
    state = RunState()
    state.add_callback(lambda r: r.generation == 2 and state.request_pause())
    worker, out = _run_in_thread(rastrigin, small(generations=5), state)
    try:
        assert state.holding.wait(timeout=60), "the run never paused"
        assert state.paused()
        assert state.last_report.generation == 2  # held: no further generation
        assert worker.is_alive()
    finally:
        state.resume()
    worker.join(timeout=60)
    assert not worker.is_alive()
    assert deterministic(out["result"].history) == deterministic(straight.history)


def test_cancel_while_paused(rastrigin):
    state = RunState()
    state.add_callback(lambda r: r.generation == 1 and state.request_pause())
    worker, out = _run_in_thread(rastrigin, small(generations=5), state)
    try:
        assert state.holding.wait(timeout=60)
    finally:
        state.request_cancel()
    worker.join(timeout=60)
    assert out["result"].cancelled
    assert out["result"].generations_done == 1


def test_cancel_before_the_first_evaluation(rastrigin):
    state = RunState()
    state.request_cancel()
    result = run(rastrigin, small(), state)
    assert result.cancelled
    assert result.history == []
    assert not result.best_evaluation.ok
    assert result.evaluations == 0


def test_submit_runs_in_the_background(rastrigin):
    from studio.optimize.background import submit

    straight = run(rastrigin, small(generations=3))
    threads = []
    given = RunState(on_report=lambda r: threads.append(threading.current_thread().name))
    state, future = submit(rastrigin, small(generations=3), given)
    assert state is given
    result = future.result(timeout=60)
    assert deterministic(result.history) == deterministic(straight.history)
    assert threads == ["studio-optimize"] * 4


def test_submit_hands_a_failed_run_to_the_future(tmp_path, rastrigin):
    from studio.optimize.background import submit

    _, future = submit(rastrigin, small(), resume=str(tmp_path / "missing.ckpt"))
    with pytest.raises(FileNotFoundError):
        future.result(timeout=60)


def test_a_failing_callback_does_not_end_the_run(rastrigin, caplog):
    def broken(report):
        raise RuntimeError("view gone")

    seen = []
    state = RunState(on_report=broken)
    state.add_callback(seen.append)
    result = run(rastrigin, small(generations=2), state)
    assert not result.cancelled and len(result.history) == 3
    assert len(seen) == 3
    assert "progress callback" in caplog.text
