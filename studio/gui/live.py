"""What the live-solve worker computes for one design snapshot.

A :class:`LiveRequest` is an immutable snapshot of the design; :class:`LiveSolve`
turns it into a :class:`LiveResult` of plain arrays (the drawings of the
layout and 3D views plus the simulation) on the worker thread, so the GUI
thread only draws. It keeps the last solution to warm-start the next solve of
a nearby design (same surface and settings), as the design asks.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from studio import workspace
from studio.lifeline import die_with_parent
from studio.workspace.model import RibbonDraw, WedgeDraw


@dataclass(frozen=True)
class LiveRequest:
    """One design to draw and solve."""

    document: Any
    solve: bool = True  # False: geometry only (e.g. while the solver is missing)


@dataclass(frozen=True)
class LiveResult:
    """Everything the views draw for one design."""

    document: Any
    centroid_2d: list[np.ndarray] = field(default_factory=list)  # (N, 2) per ribbon
    cutting_2d: list[np.ndarray] = field(default_factory=list)  # (N, 2), two per ribbon
    target_3d: list[np.ndarray] = field(default_factory=list)  # (N, 3) per ribbon
    precursor: list[np.ndarray] = field(default_factory=list)  # closed (M, 2) outlines
    #: the sandwich's thin layer at eq. 8's full width, closed (M, 2) per ribbon
    #: (empty: the design has no width variables, no thin layer is cut)
    thin_precursor: list[np.ndarray] = field(default_factory=list)
    wedges: list[WedgeDraw] = field(default_factory=list)
    ribbons: list[RibbonDraw] = field(default_factory=list)  # assembled, empty if failed
    errors: dict[str, float] = field(default_factory=dict)  # fractions (0.04 = 4 %)
    #: each ribbon's errors when the ribbons are solved apart (a framework), else empty
    ribbon_errors: list[dict[str, float]] = field(default_factory=list)
    max_strain: float | None = None
    stable: bool | None = None
    solve_error: str = ""  # why the solve failed (geometry may still be drawn)
    solved: bool = True  # False: geometry only was asked for (or no solver)
    warm: bool = False  # the solve started from the previous solution
    solve_seconds: float = 0.0
    #: intermediate designs the warm start continued through (a move too long
    #: for one warm start, see studio.assembly.simulate)
    substeps: int = 0
    #: the previous solution was offered, yet the design was solved cold (the
    #: full path from flat): what a drag must avoid
    fallback: bool = False
    #: CPU time of the live process for this request (s): with other work on
    #: the machine, what the update itself costs
    solve_cpu_seconds: float = 0.0


class LiveSolve:
    """Callable run on the worker thread: request -> LiveResult.

    Only the worker thread touches ``_last`` (or the GUI thread in synchronous
    mode, where there is no worker), so it needs no lock.
    """

    def __init__(self) -> None:
        self._last: tuple[Any, Any] | None = None  # (warm-start key, solution)
        self._memo: LiveResult | None = None  # the last assembled result

    def __call__(self, request: LiveRequest) -> LiveResult:
        doc = request.document
        if not request.solve:
            drawing = workspace.design_drawing(workspace.build(doc))
            return LiveResult(document=doc, **drawing, solved=False)
        memo = self._memo
        if memo is not None and _same_document(memo.document, doc):
            # the very design solved last (the start-up solve done before the
            # window asked, or a re-post): its result, for this request's document
            return dataclasses.replace(memo, document=doc)
        key = workspace.warm_start_key(doc)
        start = self._last[1] if self._last is not None and self._last[0] == key else None
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sim = workspace.simulate(doc, start)  # DesignProblem: the design itself is bad
        except workspace.DesignProblem:
            raise
        except Exception as exc:  # noqa: BLE001 - the solver failed: draw the target, keep the last shape
            drawing = workspace.design_drawing(workspace.build(doc))
            return LiveResult(document=doc, **drawing, solve_error=str(exc) or type(exc).__name__,
                              solve_seconds=time.perf_counter() - t0)
        self._last = (key, sim)
        # the simulation's own build gives the drawings: no second design build
        self._memo = LiveResult(
            document=doc, **workspace.design_drawing(workspace.build_of(sim)),
            ribbons=workspace.ribbons_to_draw(sim), errors=workspace.errors_of(sim),
            ribbon_errors=workspace.ribbon_errors_of(sim),
            max_strain=workspace.max_strain_of(sim), stable=workspace.stable_of(sim),
            warm=start is not None, solve_seconds=time.perf_counter() - t0,
            substeps=int(sim.substeps), fallback=bool(sim.fallback),
            solve_cpu_seconds=time.process_time() - c0,
        )
        return self._memo


def _same_document(a: Any, b: Any) -> bool:
    try:
        return bool(a is b or a == b)
    except Exception:  # noqa: BLE001 - a document whose fields do not compare plainly: not the same
        return False


# ---------------------------------------------------------------------------
# the live solve in its own process
#
# The worker thread could run LiveSolve itself, but the design build and the
# solver are Python-heavy: a second thread holding the GIL starves the GUI
# thread (measured: a 60 Hz drag took 20 s instead of 1 s, each mouse move
# waiting ~300 ms). So the one worker thread hands each snapshot to one
# dedicated child process and waits (releasing the GIL); the child keeps its
# LiveSolve, and with it the warm-start solution, between requests. The child
# is spawned and imports no Qt (this module and studio.workspace are Qt-free).

_CHILD_SOLVE: LiveSolve | None = None


def _child_init() -> None:
    global _CHILD_SOLVE
    die_with_parent()  # a killed studio must not leave its solver behind
    _CHILD_SOLVE = LiveSolve()


def _child_call(request: LiveRequest) -> LiveResult:
    assert _CHILD_SOLVE is not None
    return _CHILD_SOLVE(request)


def _child_pool():
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_child_init)


#: the child started by :func:`prestart`, until a ProcessLiveSolve adopts it
_PRESTARTED = None


def prestart(document: Any = None) -> None:
    """Start the live-solve child now and, given a document, assemble it there.

    Called by ``studio gui`` before it imports Qt and VTK (seconds on a slow
    machine): the child's own start-up (Python, numpy, the design package, the
    numba kernels from their cache) and the first solve then run beside the
    window's, and the window's first request for the same document is answered
    from the finished result. The first :class:`ProcessLiveSolve` adopts it.
    """
    global _PRESTARTED
    if _PRESTARTED is None:
        _PRESTARTED = _child_pool()
    if document is not None:
        _PRESTARTED.submit(_child_call, LiveRequest(document))


def discard_prestarted() -> None:
    """Stop a prestarted child nobody adopted (e.g. the studio exits early)."""
    global _PRESTARTED
    pool, _PRESTARTED = _PRESTARTED, None
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


class ProcessLiveSolve:
    """Callable for the worker thread: LiveSolve in one spawned child process."""

    def __init__(self) -> None:
        self._pool = None

    def __call__(self, request: LiveRequest) -> LiveResult:
        global _PRESTARTED
        from concurrent.futures.process import BrokenProcessPool

        if self._pool is None:
            self._pool, _PRESTARTED = (_PRESTARTED or _child_pool()), None
        try:
            return self._pool.submit(_child_call, request).result()
        except BrokenProcessPool as exc:
            self._pool = None  # the next request starts a fresh process
            raise RuntimeError("the live-solve process stopped; it restarts with the next "
                               "change") from exc

    def close(self) -> None:
        """Stop the child process (called after the worker thread has ended)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
