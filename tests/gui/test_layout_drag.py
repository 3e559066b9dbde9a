"""Dragging sample points in the layout view: live update, clamping, undo."""

from __future__ import annotations

import time

import numpy as np
from gui_helpers import drag, save_shot
from PySide6.QtCore import QPoint, QTimer

from studio import workspace


def _index(w, name):
    return [h.name for h in w.layout_view.handles].index(name)


def test_drag_moves_point_updates_shape_and_undo_restores(make_window, qtbot):
    w = make_window("hemisphere")
    lv = w.layout_view
    i = _index(w, "A")
    before_doc = w.state.document
    before = workspace.sample_points(before_doc).points.copy()
    lines_before = [p.path().boundingRect() for p in lv._line_items]
    draws_before = w.view3d.draw_count
    start = lv.handle_view_pos(i)
    with qtbot.waitSignal(w.liveApplied, timeout=30_000):
        drag(lv.viewport(), start, start + QPoint(30, 0), steps=8)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    after = workspace.sample_points(w.state.document).points
    assert after[i][0] > before[i][0] + 1.0  # moved to +y by some mm
    assert np.isclose(after[i][1], before[i][1], atol=1.0)
    # B = -A follows, L, O, R do not move
    np.testing.assert_allclose(after[[0, 2, 4]], before[[0, 2, 4]])
    np.testing.assert_allclose(after[_index(w, "B")], -after[i], atol=1e-9)
    assert [p.path().boundingRect() for p in lv._line_items] != lines_before
    assert w.view3d.draw_count > draws_before
    assert w.readout.labels["delta"].text().endswith("%")
    # the actor draws the mesh the in-place update wrote to: the new shape
    from studio.gui.view3d import strip_mesh
    np.testing.assert_allclose(w.view3d.drawn_ribbon_points(),
                               strip_mesh(w._last_result.ribbons).points)
    assert w.isWindowModified()
    save_shot(w, "03_after_drag")

    # the whole drag is one undo step
    assert w.undo_stack.count() == 1
    w.undo_action.trigger()
    assert w.state.document == before_doc
    np.testing.assert_allclose(workspace.sample_points(w.state.document).points, before)
    np.testing.assert_allclose([h.yz for h in lv.handles], before, atol=1e-6)
    assert not w.isWindowModified()
    w.redo_action.trigger()
    np.testing.assert_allclose(workspace.sample_points(w.state.document).points, after)


def test_two_drags_are_two_undo_steps(make_window):
    w = make_window("hemisphere")
    lv = w.layout_view
    i = _index(w, "A")
    for dx in (20, -10):
        p = lv.handle_view_pos(i)
        drag(lv.viewport(), p, p + QPoint(dx, 0), steps=4)
    assert w.undo_stack.count() == 2


def test_handle_is_kept_inside_domain(make_window, qtbot):
    w = make_window("hemisphere")
    lv = w.layout_view
    i = _index(w, "A")
    p = lv.handle_view_pos(i)
    messages = []
    w.statusBar().messageChanged.connect(messages.append)
    drag(lv.viewport(), p, p + QPoint(0, 400), steps=6)  # far below the rim
    y, z = lv.handles[i].yz
    assert np.hypot(y, z) <= 25.0 + 1e-6
    assert any("kept inside the domain D" in m for m in messages)


def test_fixed_points_do_not_move(make_window):
    w = make_window("hemisphere")
    lv = w.layout_view
    i = _index(w, "L")
    before = lv.handles[i].yz
    p = lv.handle_view_pos(i)
    drag(lv.viewport(), p, p + QPoint(30, -30), steps=4)
    assert lv.handles[i].yz == before
    assert w.undo_stack.count() == 0


def test_live_update_rate_during_scripted_drag(make_window, qtbot):
    """Drive a 60 Hz mouse for ~2 s on the threaded worker; print the rate."""
    w = make_window("hemisphere", synchronous=False)
    qtbot.waitUntil(lambda: w._last_result is not None, timeout=60_000)
    lv = w.layout_view
    i = _index(w, "A")
    start = lv.handle_view_pos(i)
    from gui_helpers import _send
    from PySide6.QtCore import Qt
    from PySide6.QtGui import QMouseEvent

    left = Qt.MouseButton.LeftButton
    applied, solve_s = [], []
    w.liveApplied.connect(lambda r: applied.append(time.perf_counter()))
    w.liveApplied.connect(lambda r: solve_s.append(r.solve_seconds))
    _send(lv.viewport(), QMouseEvent.Type.MouseButtonPress, start, left, left)
    steps = 60
    state = {"k": 0}
    timer = QTimer()
    timer.setInterval(16)

    def step():
        state["k"] += 1
        k = state["k"]
        phase = 2 * np.pi * k / steps
        pos = start + QPoint(round(25 * np.sin(phase)), round(-15 * np.sin(2 * phase)))
        _send(lv.viewport(), QMouseEvent.Type.MouseMove, pos, Qt.MouseButton.NoButton, left)
        if k >= steps:
            timer.stop()
            _send(lv.viewport(), QMouseEvent.Type.MouseButtonRelease, pos, left,
                  Qt.MouseButton.NoButton)

    t0 = time.perf_counter()
    timer.timeout.connect(step)
    timer.start()
    qtbot.waitUntil(lambda: not timer.isActive(), timeout=60_000)
    drag_seconds = time.perf_counter() - t0
    qtbot.waitUntil(lambda: not w.live.busy, timeout=60_000)
    during = [t for t in applied if t <= t0 + drag_seconds]
    rate = len(during) / drag_seconds
    print(f"\nlive update rate during a {drag_seconds:.2f} s drag at 60 Hz: "
          f"{rate:.1f} updates/s; {w.live.computed_count} computed, {w.live.stale_count} "
          f"stale requests dropped, {w.view3d.in_place_count} in-place 3D redraws, "
          f"mean solve {1000 * np.mean(solve_s or [0]):.0f} ms in the live process")
    assert applied, "the live worker applied no update"
    assert w.undo_stack.count() == 1
    save_shot(w, "04_live_drag")


def test_drag_requests_walk_to_the_mouse_in_short_steps(make_window):
    """Each drag request moves the point one short step from the last request."""
    w = make_window("hemisphere", solve=False)
    i = _index(w, "A")
    p0 = workspace.sample_points(w.state.document).points[i].copy()
    ren_win = w.view3d.plotter.ren_win
    full = tuple(ren_win.GetSize())
    w._drag_started(i)
    step = w._drag_step_mm
    assert step > 0.0
    # while dragging, the 3D view renders fewer pixels (level of detail)
    assert ren_win.GetSize()[0] < full[0]
    far = workspace.with_point(w.state.document, i, p0[0] + 5 * step, p0[1])
    first = workspace.sample_points(w._drag_step(far)).points[i]
    np.testing.assert_allclose(first, p0 + [step, 0.0], atol=1e-9)
    second = workspace.sample_points(w._drag_step(far)).points[i]
    np.testing.assert_allclose(second, p0 + [2 * step, 0.0], atol=1e-9)
    near = workspace.with_point(w.state.document, i, second[0] + 0.5 * step, second[1])
    assert w._drag_step(near) is near  # within a step: the design itself
    # much further than the walk is worth: jump there (one full solve)
    jump = workspace.with_point(w.state.document, i, p0[0], p0[1] + 40 * step)
    assert w._drag_step(jump) is jump
    w._drag_finished(i)
    assert tuple(ren_win.GetSize()) == full


def test_invalid_design_is_shown_as_failed_and_undo_restores(make_window, qtbot):
    w = make_window("hemisphere")
    good = w._last_result
    messages = []
    w.statusBar().messageChanged.connect(messages.append)
    # A near the rim off the ribbon's line: the centroid curve leaves D
    w._drag_started(1)
    w._point_moved(1, 24.0, -5.0)
    w._drag_finished(1)
    assert any("leaves D" in m for m in messages)
    # the failure is in the Errors panel, in place of numbers of another design
    assert w.readout.failed
    assert "leaves D" in w.readout.status.text() and w.readout.status.isVisible()
    assert w.readout.labels["delta"].text() == "–"
    # nothing of the earlier design floats in 3D or in the layout
    assert w.view3d._ribbon_actor is None and w.view3d._target_actor is None
    assert "U1 (mm)" not in w.view3d.plotter.scalar_bars  # no colour bar of old numbers
    assert w.layout_view._line_items == []
    assert w.shown_document is w.state.document
    assert [e for e in w.messages.find("solve") if "leaves D" in e.text]
    w.undo_action.trigger()  # and undo brings back the good design, drawn and solved
    assert w.state.document == good.document
    assert not w.readout.failed and w.readout.labels["delta"].text().endswith("%")
    assert w.view3d._ribbon_actor is not None and "U1 (mm)" in w.view3d.plotter.scalar_bars
