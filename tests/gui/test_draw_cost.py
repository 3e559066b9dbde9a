"""What a drawn live update costs the window, checked by behaviour, not by time.

A drag's update must move what is drawn, not rebuild it: the layout's line
items and the 3D view's actors stay the same objects and show the new
design; and nothing of an update may repaint the main window itself, which
Qt composites through OpenGL (it holds the 3D view's GL widget) -- under
software GL the dearest repaint there is (docs/gui.md, the drag pipeline).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPointF

from studio import workspace
from studio.gui.view3d import strip_mesh


def _path_points(item) -> np.ndarray:
    """The (y, z) mm points of a path item's polyline (scene y is -z)."""
    path = item.path()
    pts = [path.elementAt(i) for i in range(path.elementCount())]
    return np.array([(p.x, -p.y) for p in pts])


def _drag_to(w, index: int, targets) -> list:
    """Drag handle ``index`` through ``targets`` (mm), each move solved and drawn
    before the next (a synchronous window); returns the results drawn."""
    drawn = []
    w.liveApplied.connect(drawn.append)
    try:
        w._drag_started(index)
        for y, z in targets:
            w._point_moved(index, float(y), float(z))
        w._drag_finished(index)
    finally:
        w.liveApplied.disconnect(drawn.append)
    return drawn


def test_live_updates_move_the_drawn_items_instead_of_recreating_them(make_window):
    w = make_window("hemisphere")
    lv, v3 = w.layout_view, w.view3d
    i = [h.name for h in lv.handles].index("A")
    a = np.asarray(workspace.sample_points(w.state.document).points[i], dtype=float)
    line_items = list(lv._line_items)
    scene_count = len(lv.scene().items())
    actors = dict(v3.plotter.renderer.actors)
    ribbon_actor, target_actor = v3._ribbon_actor, v3._target_actor
    in_place = v3.in_place_count
    assert line_items and ribbon_actor is not None and target_actor is not None

    drawn = _drag_to(w, i, [a + (0.3 * k, 0.1 * k) for k in range(1, 5)])
    drawn = [r for r in drawn if r.ribbons]
    assert len(drawn) >= 4  # every move solved and drawn

    # the layout: the same line items (none added or removed), drawing the new lines
    assert len(lv._line_items) == len(line_items)
    assert all(x is y for x, y in zip(lv._line_items, line_items, strict=True))
    assert len(lv.scene().items()) == scene_count
    last = w._last_result
    for item, line in zip(lv._line_items, last.centroid_2d, strict=True):
        np.testing.assert_allclose(_path_points(item), line, atol=1e-9)
    # the 3D view: the same actors, the meshes written in place with the new shape
    assert dict(v3.plotter.renderer.actors).keys() == actors.keys()
    assert all(v3.plotter.renderer.actors[k] is actors[k] for k in actors)
    assert v3._ribbon_actor is ribbon_actor and v3._target_actor is target_actor
    assert v3.in_place_count - in_place >= len(drawn)
    np.testing.assert_allclose(v3.drawn_ribbon_points(), strip_mesh(last.ribbons).points)
    target = np.vstack([np.asarray(p, dtype=float) for p in last.target_3d if len(p) >= 2])
    np.testing.assert_allclose(np.asarray(target_actor.mapper.dataset.points), target)


def test_the_width_handles_follow_a_moved_ribbon_and_stay_put_for_an_unchanged_one(
        make_window):
    w = make_window("hemisphere")
    ed = w.width_editor
    assert ed.shown
    handles, curve = list(ed.handles), ed._curve
    before = [h.pos() for h in handles]
    # the same document again (as every mouse move of a drag sends it): nothing moves
    w._sync_profile(w.state.document)
    ed.set_ribbon(w._last_result.centroid_2d[0], w._domain_size())
    assert [h.pos() for h in ed.handles] == before
    # ribbon 0 moved by a drag: the same handles, standing on its new line
    i = [h.name for h in w.layout_view.handles].index("A")
    a = np.asarray(workspace.sample_points(w.state.document).points[i], dtype=float)
    _drag_to(w, i, [a + (1.0, 0.5)])
    assert all(x is y for x, y in zip(ed.handles, handles, strict=True))
    assert ed._curve is curve
    assert [h.pos() for h in ed.handles] != before
    line = np.asarray(w._last_result.centroid_2d[0], dtype=float)
    mid = ed.handle_of(0)  # the joint's control stands over the line's middle node
    anchor = line[(len(line) - 1) // 2]
    np.testing.assert_allclose(mid.anchor, anchor, atol=1e-9)
    expected = mid.anchor + ed.values[0] * ed.height * mid.normal
    assert mid.pos() == QPointF(float(expected[0]), -float(expected[1]))


class _PaintCounter(QObject):
    def __init__(self) -> None:
        super().__init__()
        self.paints = 0

    def eventFilter(self, obj, event):
        if event.type() == QEvent.Type.Paint:
            self.paints += 1

        return False


def test_an_update_repaints_the_widgets_it_changes_not_the_main_window(make_window, qtbot):
    w = make_window("hemisphere")
    i = [h.name for h in w.layout_view.handles].index("A")
    a = np.asarray(workspace.sample_points(w.state.document).points[i], dtype=float)
    assert _drag_to(w, i, [a + (0.3, 0.1)])
    w.view3d.render()
    qtbot.wait(300)  # the window's own paints of the drag and its release are over
    counter = _PaintCounter()
    w.installEventFilter(counter)
    try:
        # what each update of a drag changes: the 3D view's render, the status
        # bar's message, the busy bar shown and hidden, text in the docks
        for k in range(4):
            w.view3d.render()
            w.statusBar().showMessage(f"assembled: update {k}", 3000)
            w.busy_bar.setVisible(k % 2 == 0)
            w.width_bar.show_cut(1.0 + 0.1 * k, [1.5, 2.0 + k], 1.2)
            w.readout.show_rate(10.0 + k)
            qtbot.wait(40)
        w.busy_bar.setVisible(False)
        qtbot.wait(100)
    finally:
        w.removeEventFilter(counter)
    assert counter.paints == 0
