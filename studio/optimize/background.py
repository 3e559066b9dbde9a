"""Start a run on a background thread, as a GUI does (Orange3's pattern):
the widget keeps the :class:`RunState` to cancel, pause and resume, and the
future to collect the :class:`RunResult`; reports arrive through the state's
callbacks on the run's thread, to be forwarded to the GUI thread."""

from __future__ import annotations

import threading
from concurrent.futures import Future

from studio.optimize.aga import run
from studio.optimize.evaluation_map import MapFn
from studio.optimize.problem import Problem
from studio.optimize.result import RunResult
from studio.optimize.settings import AGASettings
from studio.optimize.state import RunState


def submit(
    problem: Problem,
    settings: AGASettings | None = None,
    state: RunState | None = None,
    *,
    resume: str | None = None,
    map_fn: MapFn | None = None,
) -> tuple[RunState, Future[RunResult]]:
    """Run :func:`studio.optimize.run` on a new daemon thread.

    The future holds the result, or the exception if the run itself failed
    (evaluation failures never raise; they are penalised and counted).
    """
    state = state if state is not None else RunState()
    future: Future[RunResult] = Future()
    future.set_running_or_notify_cancel()

    def target() -> None:
        try:
            result = run(problem, settings, state, resume=resume, map_fn=map_fn)
        except BaseException as exc:  # noqa: BLE001 - handed to the future's owner
            future.set_exception(exc)
        else:
            future.set_result(result)

    # daemon: a window closed mid-run must not keep the application alive
    threading.Thread(target=target, name="studio-optimize", daemon=True).start()
    return state, future
