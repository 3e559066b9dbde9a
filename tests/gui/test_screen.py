"""What the X screen shows, read from the X server itself, not from Qt.

``QWidget.grab()`` renders the widgets offscreen, so it showed a 3D view
while the screen showed a black pane. These tests ask the X server for the
pixels of the screen (GetImage on the root window, over their own python-xlib
connection) after the studio has drawn, as a screenshot tool or a person's
eyes would get them.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from gui_helpers import ARTIFACTS, drag
from PySide6.QtCore import QEvent, QObject, QPoint
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import QApplication, QMessageBox, QWidget

# a hard import: python-xlib is in the test extra, and a missing one must not
# quietly skip the only tests that look at the screen
from Xlib import X
from Xlib import display as xlib_display


@pytest.fixture(autouse=True)
def _on_x(qapp):
    if QGuiApplication.platformName() != "xcb" or not os.environ.get("DISPLAY"):
        pytest.skip("reads the X screen: needs the xcb platform and a DISPLAY (Xvfb)")


def capture_screen(x: int, y: int, w: int, h: int) -> np.ndarray:
    """(h, w, 3) uint8 RGB of the X screen's rectangle, as the X server has it."""
    d = xlib_display.Display(os.environ["DISPLAY"])
    try:
        root = d.screen().root
        geo = root.get_geometry()
        x0, y0 = max(0, x), max(0, y)
        x1, y1 = min(geo.width, x + w), min(geo.height, y + h)
        assert x1 > x0 and y1 > y0, f"rectangle {x, y, w, h} is off the screen"
        image = root.get_image(x0, y0, x1 - x0, y1 - y0, X.ZPixmap, 0xFFFFFFFF)
        rows, cols = y1 - y0, x1 - x0
        data = np.frombuffer(image.data, dtype=np.uint8)
        if image.depth == 24 and data.size == rows * cols * 4:
            # 32 bits per pixel, little-endian: B, G, R, pad
            return data.reshape(rows, cols, 4)[..., 2::-1].copy()
        if image.depth == 16 and data.size % rows == 0 and data.size // rows >= 2 * cols:
            # RGB565 (pytest-xvfb's default screen), widened to 8 bits a channel; X pads
            # each row to 32 bits, so an odd width has 2 bytes more a row
            stride = data.size // rows
            v = (data.reshape(rows, stride)[:, : 2 * cols].copy().view("<u2")
                 .astype(np.uint32))
            rgb = np.stack([(v >> 11) & 31, (v >> 5) & 63, v & 31], axis=-1)
            return (rgb * 255 // np.array([31, 63, 31])).astype(np.uint8)
        raise AssertionError(f"X image of depth {image.depth}, {data.size} bytes: not read here")
    finally:
        d.close()


def capture_widget(widget: QWidget) -> np.ndarray:
    """The X screen where ``widget`` is (its global rectangle)."""
    QApplication.processEvents()
    top_left = widget.mapToGlobal(QPoint(0, 0))
    return capture_screen(top_left.x(), top_left.y(), widget.width(), widget.height())


def colour_count(img: np.ndarray) -> tuple[int, float]:
    """(distinct colours, share of the commonest colour) of an RGB image."""
    packed = (img[..., 0].astype(np.uint32) << 16) | (img[..., 1].astype(np.uint32) << 8) \
        | img[..., 2]
    _, counts = np.unique(packed, return_counts=True)
    return len(counts), float(counts.max() / packed.size)


def changed_share(a: np.ndarray, b: np.ndarray, tol: int = 24) -> float:
    """Share of pixels that differ by more than ``tol`` in some channel."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > tol).mean())


def wait_for_screen(qtbot, widget, ok, timeout_s: float = 10.0) -> np.ndarray:
    """Capture ``widget`` until ``ok(img)`` (the GL pane paints a little later)."""
    deadline = time.monotonic() + timeout_s
    img = capture_widget(widget)
    while not ok(img) and time.monotonic() < deadline:
        qtbot.wait(100)
        img = capture_widget(widget)
    return img


def save_png(img: np.ndarray, name: str) -> None:
    from PySide6.QtGui import QImage

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    h, w, _ = img.shape
    data = np.ascontiguousarray(img)
    QImage(data.data, w, h, 3 * w, QImage.Format.Format_RGB888).save(str(ARTIFACTS / name))


def drawn(img: np.ndarray) -> bool:
    n, top = colour_count(img)
    return n > 200 and top < 0.95


def _index(w, name):
    return [h.name for h in w.layout_view.handles].index(name)


def test_3d_pane_is_on_the_screen_and_follows_a_drag(make_window, qtbot):
    w = make_window("hemisphere")
    assert w._last_result is not None and w._last_result.ribbons
    view = w.view3d
    before = wait_for_screen(qtbot, view, drawn)
    save_png(before, "screen_3d_before_drag.png")
    n, top = colour_count(before)
    # a black (or any one-colour) pane is what the screen showed with the old embedding
    assert drawn(before), f"3D pane on the screen: {n} colours, the commonest {100 * top:.1f} %"
    # the white background and the assembled shape's colour map are both there
    assert (before.min(axis=2) > 240).mean() > 0.2, "no white background: the pane is not drawn"
    assert (before.max(axis=2) < 30).mean() < 0.2, "the pane is mostly black"

    # an unchanged design redrawn gives the same pixels: a change below is the drag's
    view.render()
    again = wait_for_screen(qtbot, view, drawn)
    assert changed_share(before, again) < 0.002

    lv = w.layout_view
    start = lv.handle_view_pos(_index(w, "A"))
    drag(lv.viewport(), start, start + QPoint(35, 0), steps=8)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    after = wait_for_screen(qtbot, view, lambda img: changed_share(before, img) > 0.01)
    save_png(after, "screen_3d_after_drag.png")
    share = changed_share(before, after)
    assert share > 0.01, f"the 3D pane on the screen did not follow the drag ({100 * share:.2f} %)"
    assert drawn(after)


def test_a_dialog_closed_over_the_3d_pane_leaves_nothing_behind(make_window, qtbot):
    w = make_window("hemisphere")
    view = w.view3d
    before = wait_for_screen(qtbot, view, drawn)
    box = QMessageBox(QMessageBox.Icon.Information, "Buckle Studio",
                      "a dialog over the 3D view " * 3, QMessageBox.StandardButton.Ok, w)
    box.setModal(False)
    box.show()
    qtbot.waitExposed(box)
    centre = view.mapToGlobal(view.rect().center())
    box.move(centre.x() - box.width() // 2, centre.y() - box.height() // 2)
    covered = wait_for_screen(qtbot, view, lambda img: changed_share(before, img) > 0.005)
    assert changed_share(before, covered) > 0.005, "the dialog never showed over the pane"
    box.close()
    box.deleteLater()
    after = wait_for_screen(qtbot, view, lambda img: changed_share(before, img) < 0.002)
    share = changed_share(before, after)
    assert share < 0.002, f"{100 * share:.2f} % of the pane still shows the closed dialog"


def test_screenshot_file_shows_what_the_screen_shows(make_window, qtbot, tmp_path):
    from PySide6.QtGui import QImage

    from studio.gui.capture import screenshot

    w = make_window("hemisphere")
    on_screen = wait_for_screen(qtbot, w.view3d, drawn)
    path = tmp_path / "shot.png"
    assert screenshot(w, path)
    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    assert (image.width(), image.height()) == (w.width(), w.height())
    ptr = image.constBits()
    rows = np.frombuffer(ptr, dtype=np.uint8).reshape(image.height(), image.bytesPerLine())
    shot = rows[:, : 3 * image.width()].reshape(image.height(), image.width(), 3)
    origin = w.view3d.mapTo(w, QPoint(0, 0))
    pane = shot[origin.y(): origin.y() + w.view3d.height(),
                origin.x(): origin.x() + w.view3d.width()]
    assert drawn(pane), "the screenshot's 3D pane is not drawn"
    share = changed_share(on_screen, pane)
    assert share < 0.01, f"the screenshot's 3D pane differs from the screen in {100 * share:.2f} %"
    whole = capture_widget(w)
    assert changed_share(whole, shot) < 0.01, "the screenshot differs from the screen"


def test_view_menu_screenshot_is_the_screen_too(make_window, qtbot, tmp_path, monkeypatch):
    """View > Save screenshot writes what the screen shows, as --screenshot does."""
    from PySide6.QtGui import QImage
    from PySide6.QtWidgets import QFileDialog

    w = make_window("hemisphere")
    wait_for_screen(qtbot, w.view3d, drawn)
    path = tmp_path / "menu.png"
    monkeypatch.setattr(QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(path), "PNG (*.png)")))
    w.save_screenshot()
    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    assert (image.width(), image.height()) == (w.width(), w.height())
    rows = np.frombuffer(image.constBits(), dtype=np.uint8).reshape(image.height(),
                                                                    image.bytesPerLine())
    shot = rows[:, : 3 * image.width()].reshape(image.height(), image.width(), 3)
    assert changed_share(capture_widget(w), shot) < 0.01, "the saved screenshot is not the screen"


class _PaintCounter(QObject):
    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def eventFilter(self, obj, event) -> bool:
        if event.type() == QEvent.Type.Paint:
            self.count += 1
        return False


def _label_repaint_ms(w, qtbot) -> float:
    """Median wall time of a readout label's repaint and its flush to the window (ms)."""
    qtbot.wait(1000)  # start-up paints settled: a repaint() then paints at once
    label = w.readout.labels["rate"]
    assert not label.visibleRegion().isEmpty(), "the label is not on screen"
    counter = _PaintCounter()
    label.installEventFilter(counter)
    times = []
    for k in range(20):
        label.setText(f"{k} /s")
        t0 = time.perf_counter()
        label.repaint()
        QApplication.processEvents()
        times.append(time.perf_counter() - t0)
    label.removeEventFilter(counter)
    # a repaint that painted nothing measures nothing: make sure they painted
    assert counter.count >= 15, f"only {counter.count} of 20 repaints painted the label"
    return 1000 * float(np.median(times))


def test_label_repaints_stay_off_the_gl_compositor(make_window, qtbot, monkeypatch):
    """The reason the 3D view is a native child: measured against the plain embedding.

    With the QOpenGLWidget among alien widgets, Qt composites the whole window
    through GL on every repaint (tens of ms in llvmpipe); a native child keeps
    it to the 3D pane. Compared in one run, so the machine's speed cancels.
    """
    from studio.gui.view3d import EMBED_ENV

    monkeypatch.setenv(EMBED_ENV, "direct")
    plain = make_window("hemisphere")
    assert not plain.view3d.is_native
    direct_ms = _label_repaint_ms(plain, qtbot)
    plain.shutdown()
    plain.close()
    monkeypatch.delenv(EMBED_ENV)
    w = make_window("hemisphere")
    assert w.view3d.is_native
    native_ms = _label_repaint_ms(w, qtbot)
    print(f"\nlabel repaint: {native_ms:.2f} ms with the native 3D child, "
          f"{direct_ms:.2f} ms with the plain embedding")
    assert native_ms < direct_ms / 3, (native_ms, direct_ms)
    drawn_now = wait_for_screen(qtbot, w.view3d, drawn)
    assert drawn(drawn_now)


def test_a_caged_framework_is_on_the_screen_layout_and_3d(make_window, qtbot):
    """The ellipsoid's framework as the X screen shows it: every ribbon's
    cutting lines and handles in the layout, every assembled ribbon in 3D."""
    w = make_window("ellipsoid")
    assert w._last_result is not None and len(w._last_result.ribbons) == 8
    shot = wait_for_screen(qtbot, w.view3d, drawn)
    save_png(shot, "screen_caged_3d.png")
    assert drawn(shot) and (shot.min(axis=2) > 240).mean() > 0.2
    layout = wait_for_screen(qtbot, w.layout_view, drawn)
    save_png(layout, "screen_caged_layout.png")
    save_png(capture_widget(w), "screen_caged_window.png")

    def share(colour: str, tol: int = 40) -> float:
        rgb = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
        return float((np.abs(layout.astype(int) - rgb).max(axis=2) < tol).mean())

    # dashed green cutting lines, blue end handles and red inner handles are drawn
    assert share("#3a8a3a") > 0.001, "no cutting lines on the screen"
    assert share("#2060c0") > 0.002, "no end handles on the screen"
    assert share("#d04020") > 0.002, "no inner handles on the screen"
