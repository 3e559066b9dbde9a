"""A scripted drag in the real studio, measured: what ``studio bench live`` runs.

The window is the real MainWindow with its layout view and its live-solve
worker thread feeding the spawned live-solve process, exactly as ``studio
gui`` opens it. The mouse is real QMouseEvents sent to the layout view's
viewport at a fixed rate (60 Hz by default): press on a handle, move it
along a closed path about where it was, release. What is measured:

- the update rate: shapes drawn (``MainWindow.liveApplied`` with ribbons)
  per second while the button is held;
- the latency of each mouse move: from the move to the first shape drawn
  whose request was posted at or after it (the request may be a short step
  towards the mouse, see MainWindow._drag_step), p50/p90/p99;
- the fallbacks: solves during the drag that had the last solution to start
  from and still went the full path from flat (``LiveResult.fallback``), and
  the sub-steps the warm starts continued through.

Run ``python -m studio.gui.live_bench --preset hemisphere`` on a display;
``studio bench live`` (studio.cli.bench_live) starts an Xvfb when there is
none and runs this module in it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from PySide6.QtCore import QEventLoop, QPoint, QPointF, QSettings, Qt, QTimer
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication

from studio import workspace

#: the handle each preset's drag moves when none is named: the central
#: strategy's A, an inner point of the caged ellipsoid (R2.B2 lies over
#: R1.B1 of the default layout: a press there takes R2.B2)
DEFAULT_HANDLES = {"central": "A", "caged": "R2.B2"}
FIRST_SHAPE_TIMEOUT_S = 180.0
SETTLE_TIMEOUT_S = 120.0


@dataclass
class DragStats:
    """What one scripted drag measured (seconds, mm, counts)."""

    preset: str
    handle: str
    seconds: float  # the button held
    mouse_moves: int
    updates_drawn: int  # shapes drawn while the button was held
    rate_per_s: float
    latency_ms: dict[str, float] = field(default_factory=dict)  # p50, p90, p99, max
    fallbacks: int = 0  # cold solves although a warm start was offered
    cold_solves: int = 0  # solves during the drag without any start
    substeps: int = 0  # intermediate designs the warm starts continued through
    solve_errors: int = 0
    computed: int = 0  # requests the live process answered during the drag
    stale: int = 0  # requests replaced before they were computed
    largest_move_mm: float = 0.0  # largest step between two solved designs of the drag
    surface_size_mm: float = 0.0  # the size the 2 % refer to (half D's largest extent)
    child_solve_ms_median: float = 0.0  # one request in the live process (wall time)
    child_cpu_ms_median: float = 0.0  # its CPU time there
    first_shape_s: float = 0.0  # window shown to the first shape drawn
    #: CPU time of the studio's own process (GUI thread, worker thread, the
    #: renderer's threads) while the button was held, per shape drawn
    gui_cpu_ms_per_update: float = 0.0
    load_average: float = 0.0  # of the machine over the last minute, at the end of the drag


def _spin(until, timeout_s: float, poll_ms: int = 10) -> bool:
    """Run the event loop (sleeping when idle) until ``until()`` or the timeout."""
    if until():
        return True
    loop = QEventLoop()
    deadline = time.perf_counter() + timeout_s
    timer = QTimer()
    timer.setInterval(poll_ms)

    def check() -> None:
        if until() or time.perf_counter() > deadline:
            loop.quit()

    timer.timeout.connect(check)
    timer.start()
    loop.exec()  # safe: a Qt event loop, quit by the timer
    timer.stop()
    return bool(until())


def _send(widget, kind, pos: QPoint, button, buttons) -> None:
    event = QMouseEvent(kind, QPointF(pos), QPointF(widget.mapToGlobal(pos)), button, buttons,
                        Qt.KeyboardModifier.NoModifier)
    QApplication.sendEvent(widget, event)


def surface_size(window) -> float:
    """Half the largest extent of D (mm): the drag's own scale of its steps."""
    boundary, _ = workspace.domain_drawing(workspace.surface_of(window.state.document))
    return 0.5 * float(np.ptp(np.asarray(boundary, dtype=float), axis=0).max())


def _path(p0: np.ndarray, centre: np.ndarray, amplitude: float):
    """The hand's position (mm) at the fraction f of the drag: a closed
    figure-of-eight about p0, ``amplitude`` along the ray from D's centre (the
    way a ribbon's point moves without crossing its neighbours), 0.15 of it
    across."""
    radial = p0 - centre
    norm = float(np.hypot(*radial))
    u = radial / norm if norm > 1e-9 else np.array([0.0, -1.0])
    v = np.array([-u[1], u[0]])

    def at(f: float) -> np.ndarray:
        t = 2.0 * math.pi * f
        return p0 + amplitude * (math.sin(t) * u + 0.15 * math.sin(2.0 * t) * v)

    return at


def scripted_drag(window, handle: str | None = None, *, seconds: float = 3.0, hz: float = 60.0,
                  amplitude: float = 0.06) -> DragStats:
    """Drag ``handle`` (a strategy key, e.g. "A" or "R1.B1"; default per
    strategy) of the window's document with real mouse events for ``seconds``
    along a figure-of-eight of ``amplitude`` x the surface size, then release
    and wait until the released design is drawn.

    The hand moves in time, as a real one does: every 1/hz s the mouse is
    sent to where the hand is *now*; while the window is busy with a move
    the ticks in between are skipped and the next move jumps further, as the
    X server and Qt compress a real mouse's motion events (sent one by one,
    a busy window would fall behind the hand and the drag last longer)."""
    w = window
    doc = w.state.document
    pts = workspace.sample_points(doc)
    key = handle or DEFAULT_HANDLES.get(workspace.strategy_name(doc), "")
    if key not in pts.keys:
        raise ValueError(f"the design has no handle {key!r} (it has {', '.join(pts.keys[:8])}…)")
    index = pts.keys.index(key)
    if not pts.movable[index]:
        raise ValueError(f"handle {key!r} is fixed")
    size = surface_size(w)
    centre = np.asarray(workspace.surface_of(doc).domain.center, dtype=float)
    path = _path(np.asarray(pts.points[index], dtype=float), centre, amplitude * size)
    lv = w.layout_view
    vp = lv.viewport()
    left, none = Qt.MouseButton.LeftButton, Qt.MouseButton.NoButton

    moves: list[float] = []  # time of each mouse move
    posted: dict[int, int] = {}  # id(request document) -> mouse moves sent before it
    keep: list = []  # the posted documents, so their ids stay theirs
    drawn: list[tuple[float, object, object]] = []  # (time, request document, result)
    failed: list[float] = []
    grabbed: list[int] = []
    submit = w.live.submit

    def recording_submit(request):
        keep.append(request.document)
        posted[id(request.document)] = len(moves)
        return submit(request)

    def on_finished(outcome) -> None:
        # connected after the window's own slot: it runs once the result is drawn
        if not outcome.ok or outcome.result.solve_error:
            failed.append(time.perf_counter())
        elif outcome.result.ribbons:
            drawn.append((time.perf_counter(), outcome.request.document, outcome.result))

    w.live.submit = recording_submit  # observe what the window posts; it posts as always
    w.live.finished.connect(on_finished)
    lv.dragStarted.connect(grabbed.append)
    computed0, stale0 = w.live.computed_count, w.live.stale_count
    try:
        start = lv.handle_view_pos(index)
        _send(vp, QMouseEvent.Type.MouseButtonPress, start, left, left)
        if grabbed != [index]:
            _send(vp, QMouseEvent.Type.MouseButtonRelease, start, left, none)
            raise RuntimeError(f"the press on {key!r} grabbed "
                               f"{[pts.keys[i] for i in grabbed] or 'nothing'}: another handle "
                               "lies over it, name another one")
        state = {"t0": 0.0, "end": 0.0}
        loop = QEventLoop()
        timer = QTimer()
        timer.setTimerType(Qt.TimerType.PreciseTimer)
        timer.setInterval(max(1, round(1000.0 / hz)))

        def step() -> None:
            now = time.perf_counter()
            f = min(1.0, (now - state["t0"]) / seconds)
            y, z = path(f)
            pos = lv.mapFromScene(QPointF(float(y), -float(z)))
            moves.append(now)
            _send(vp, QMouseEvent.Type.MouseMove, pos, none, left)
            if f >= 1.0:
                timer.stop()
                state["end"] = time.perf_counter()
                _send(vp, QMouseEvent.Type.MouseButtonRelease, pos, left, none)
                loop.quit()

        timer.timeout.connect(step)
        cpu0 = time.process_time()
        t0 = state["t0"] = time.perf_counter()
        timer.start()
        loop.exec()  # safe: a Qt event loop, quit after the release
        held = state["end"] - t0
        cpu = time.process_time() - cpu0
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
        computed_drag = w.live.computed_count - computed0
        stale_drag = w.live.stale_count - stale0
        during = [(t, d, r) for t, d, r in drawn if t <= state["end"]]
        errors = sum(t <= state["end"] for t in failed)
        _spin(lambda: not w.live.busy and w.shown_document is w.state.document,
              SETTLE_TIMEOUT_S)
    finally:
        del w.live.submit  # the worker's own method again
        w.live.finished.disconnect(on_finished)
        lv.dragStarted.disconnect(grabbed.append)
    # latency: each move is answered by the first drawing of a request posted after it
    latencies = []
    served = 0
    for t, d, _ in drawn:
        upto = posted.get(id(d), 0)
        while served < upto and served < len(moves):
            latencies.append(t - moves[served])
            served += 1
    lat = np.asarray(latencies) * 1000.0
    solved = [(d, r) for _, d, r in during if r.solved]
    steps = []
    last = None
    for d, _ in solved:
        p = np.asarray(workspace.sample_points(d).points[index], dtype=float)
        if last is not None:
            steps.append(float(np.hypot(*(p - last))))
        last = p
    return DragStats(
        preset=str(workspace.surface_key(doc)).strip('"'), handle=key, seconds=held,
        mouse_moves=len(moves), updates_drawn=len(during),
        rate_per_s=len(during) / held if held > 0 else 0.0,
        latency_ms=({q: float(np.percentile(lat, int(q[1:]))) for q in ("p50", "p90", "p99")}
                    | {"max": float(lat.max())}) if lat.size else {},
        fallbacks=sum(bool(r.fallback) for _, r in solved),
        cold_solves=sum(not r.warm for _, r in solved),
        substeps=sum(int(r.substeps) for _, r in solved),
        solve_errors=errors,
        computed=computed_drag, stale=stale_drag,
        largest_move_mm=max(steps, default=0.0), surface_size_mm=size,
        gui_cpu_ms_per_update=1000.0 * cpu / max(len(during), 1), load_average=load,
        child_solve_ms_median=1000.0 * float(np.median([r.solve_seconds for _, r in solved]))
        if solved else 0.0,
        child_cpu_ms_median=1000.0 * float(np.median([r.solve_cpu_seconds for _, r in solved]))
        if solved else 0.0,
    )


def warm_up(window, handle: str | None = None) -> None:
    """A short drag whose figures are dropped, then undone: the live process
    loads (or, after a change of the solver, compiles) the numba kernels of
    the warm start on its first drag update, seconds the measured drag must
    not include; a studio pays them once per session."""
    scripted_drag(window, handle, seconds=0.5, amplitude=0.01)
    window.undo_action.trigger()
    _spin(lambda: not window.live.busy and window.shown_document is window.state.document,
          SETTLE_TIMEOUT_S)


def run(preset: str, handle: str | None = None, *, seconds: float = 3.0, hz: float = 60.0,
        amplitude: float = 0.06) -> DragStats:
    """Open the studio on ``preset`` as ``studio gui`` does (the live child
    prestarted on it), wait for the first shape, drag, close."""
    from studio.design.document import load_source
    from studio.gui import live
    from studio.gui.app import application

    doc = load_source(preset)
    live.prestart(doc)
    application()
    from studio.gui.main_window import MainWindow  # after the QApplication exists

    with tempfile.TemporaryDirectory(prefix="studio-bench-live-") as tmp:
        settings = QSettings(str(Path(tmp) / "settings.ini"), QSettings.Format.IniFormat)
        w = MainWindow(settings=settings, recovery_path=Path(tmp) / "recovery.json",
                       offer_recovery=False)
        try:
            w.show()
            t0 = time.perf_counter()
            w.load_initial(preset)
            if not _spin(lambda: w._last_result is not None, FIRST_SHAPE_TIMEOUT_S):
                raise RuntimeError(f"the studio drew no shape of {preset} in "
                                   f"{FIRST_SHAPE_TIMEOUT_S:.0f} s")
            first = time.perf_counter() - t0
            _spin(lambda: not w.live.busy, SETTLE_TIMEOUT_S)
            warm_up(w, handle)
            stats = scripted_drag(w, handle, seconds=seconds, hz=hz, amplitude=amplitude)
            stats.preset = preset
            stats.first_shape_s = first
            return stats
        finally:
            w.undo_stack.setClean()  # nothing of a benchmark is saved
            w.shutdown()
            w.close()
            w.deleteLater()
            QApplication.processEvents()
            live.discard_prestarted()


def main(argv: list[str] | None = None) -> int:
    """``python -m studio.gui.live_bench``: one drag, its figures as JSON on stdout."""
    p = argparse.ArgumentParser(prog="python -m studio.gui.live_bench")
    p.add_argument("--preset", default="hemisphere")
    p.add_argument("--handle", default=None)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--hz", type=float, default=60.0)
    p.add_argument("--amplitude", type=float, default=0.06)
    args = p.parse_args(argv)
    from studio.geometry.errors import StudioInputError
    try:
        stats = run(args.preset, args.handle, seconds=args.seconds, hz=args.hz,
                    amplitude=args.amplitude)
    except (ValueError, RuntimeError, StudioInputError) as exc:
        print(json.dumps({"error": " ".join(str(exc).split())}))
        return 2
    print(json.dumps(asdict(stats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
