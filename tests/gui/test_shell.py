"""The window opens on the hemisphere, assembled and drawn; the screenshot mode."""

from __future__ import annotations

from gui_helpers import save_shot
from PySide6.QtWidgets import QDockWidget

from studio import workspace


def test_opens_with_hemisphere_and_draws_it(make_window):
    w = make_window("hemisphere")
    assert workspace.surface_key(w.state.document) == "hemisphere"
    docks = {d.windowTitle() for d in w.findChildren(QDockWidget)}
    assert {"Surface", "Layout (YZ, mm)", "Optimize", "Errors", "Messages"} <= docks
    menus = [a.text() for a in w.menuBar().actions()]
    assert menus == ["&File", "&Edit", "&View", "&Settings", "&Help"]
    # the layout shows ribbon 0's sample points: L, A, O, B, R with L, O, R fixed
    names = [h.name for h in w.layout_view.handles]
    assert names == ["L", "A", "O", "B", "R"]
    assert [h.movable for h in w.layout_view.handles] == [False, True, False, True, False]
    assert len(w.layout_view._line_items) == workspace.settings_of(w.state.document).n_ribbons
    assert w._last_result is not None
    assert w.view3d.draw_count >= 1
    assert w.readout.labels["delta"].text().endswith("%")
    for name in ("iso", "top", "side"):
        w.view3d.set_camera(name)
    w.view3d.set_camera("iso")
    save_shot(w, "01_hemisphere")


def test_precursor_toggle_shows_outlines_with_dimensions(make_window, qtbot):
    w = make_window("hemisphere")
    w.docks["Layout (YZ, mm)"].raise_()
    click_check(qtbot, w.precursor_toggle)
    assert w.layout_view.showing_precursor
    texts = [i.text() for i in w.layout_view._precursor_items if hasattr(i, "text")]
    assert texts and all(t.endswith(" mm") for t in texts)
    assert not any(h.isVisible() for h in w.layout_view.handles)
    save_shot(w.layout_view, "02_precursor")
    click_check(qtbot, w.precursor_toggle)
    assert all(h.isVisible() for h in w.layout_view.handles)


def test_screenshot_command_writes_png(tmp_path):
    from PySide6.QtGui import QImage

    from studio import launcher
    from studio.gui.workers import running_threads

    out = tmp_path / "shot.png"
    # `studio gui hemisphere --screenshot PATH`, in-process through the launcher
    assert launcher.main(["gui", "hemisphere", "--screenshot", str(out)]) == 0
    image = QImage(str(out))
    assert not image.isNull() and image.width() > 800
    assert not running_threads()


def click_check(qtbot, box):
    """Click a check box on its indicator (its centre may be empty space)."""
    from PySide6.QtCore import QPoint, Qt

    qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=QPoint(8, box.height() // 2))
