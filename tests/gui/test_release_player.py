"""The release player under the 3D view: the states computed in a worker, the
slider driving the view (read back from the X screen), Play, the colour
choice, flags as ticks and in Messages, the GIF export, a new design dropping
the path."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from gui_helpers import ARTIFACTS
from PySide6.QtCore import QPoint
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import QPushButton
from test_screen import capture_screen, capture_widget, changed_share, colour_count, save_png

from studio.gui.release_player import BAR_NAME, DIP_COLOUR, STEPS


def _x_screen():
    if QGuiApplication.platformName() != "xcb" or not os.environ.get("DISPLAY"):
        pytest.skip("reads the X screen: needs the xcb platform and a DISPLAY (Xvfb)")


@pytest.fixture
def player_window(make_window, qtbot):
    w = make_window("hemisphere")
    assert w._last_result is not None and w._last_result.ribbons
    p = w.release_player
    assert not p.slider.isEnabled()  # nothing to scrub before the path is solved
    with qtbot.waitSignal(p.computed, timeout=120_000) as sig:
        p.compute_button.click()
    assert sig.args[0].ok, sig.args[0].error
    assert p.path is not None and p.slider.isEnabled() and p.slider.value() == STEPS
    return w


def _drawn(img):
    n, top = colour_count(img)
    return n > 200 and top < 0.97


def _screen(qtbot, view, ok=_drawn):
    img = capture_widget(view)
    for _ in range(50):
        if ok(img):
            break
        qtbot.wait(100)
        img = capture_widget(view)
    return img


def test_the_slider_drives_the_3d_view_on_the_screen(player_window, qtbot):
    _x_screen()
    w = player_window
    p, view = w.release_player, w.view3d
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with qtbot.waitSignal(p.frameShown, timeout=5000):
        p.slider.setValue(round(0.2 * STEPS))
    pts_02 = view.drawn_ribbon_points()
    st = p.path.at(0.2)
    half = 0.5 * p.path.width[0][:, None] * st.triads[0][:, :, 1]
    np.testing.assert_allclose(pts_02[:2 * len(st.points[0]):2], st.points[0] - half, atol=1e-9)
    low = _screen(qtbot, view)
    save_png(low, "release_player_0.2.png")
    with qtbot.waitSignal(p.frameShown, timeout=5000):
        p.slider.setValue(STEPS)
    high = _screen(qtbot, view, lambda img: _drawn(img) and changed_share(low, img) > 0.01)
    save_png(high, "release_player_1.0.png")
    assert _drawn(low) and _drawn(high), "a blank 3D pane"
    assert changed_share(low, high) > 0.01, "the screen did not change between 0.2 and 1"
    # at 1 the view draws the solved shape itself
    np.testing.assert_allclose(view.drawn_ribbon_points()[0::2][:61],
                               w._last_result.ribbons[0].points
                               - 0.5 * w._last_result.ribbons[0].width[:, None]
                               * w._last_result.ribbons[0].e2, atol=1e-9)
    assert "release 1.000" in p.label.text()


def test_play_runs_to_the_end_and_colour_by_height_retitles_the_bar(player_window, qtbot):
    w = player_window
    p = w.release_player
    shown = []
    p.frameShown.connect(shown.append)
    p.play_button.setChecked(True)  # from the end: starts again at 0
    assert p.play_button.text() == "Pause"
    qtbot.waitUntil(lambda: not p.play_button.isChecked(), timeout=20_000)
    assert shown[0] == 0.0 and shown[-1] == 1.0 and len(shown) >= 5
    assert np.all(np.diff(shown) > 0)
    assert p.play_button.text() == "Play"
    p.colour.setCurrentIndex(1)
    bar = w.view3d.plotter.scalar_bars[BAR_NAME]
    assert bar.GetTitle() == "height (mm)"
    lo, hi = bar.GetLookupTable().GetRange()
    assert lo == pytest.approx(min(h.min() for h in p.path.height), abs=1e-9)
    assert hi == pytest.approx(max(h.max() for h in p.path.height), abs=1e-9)
    # the ribbons themselves are coloured on that scale (not the last mapper added)
    rng = w.view3d.plotter.actors["ribbons"].mapper.scalar_range
    assert rng == pytest.approx((lo, hi), abs=1e-9)
    # back to the assembled drawing: the view's own colour bar again
    p.back_button.click()
    assert bar.GetTitle() == BAR_NAME


def test_no_flags_on_the_hemisphere_and_a_flag_shown_as_tick_and_message(player_window, qtbot):
    w = player_window
    p = w.release_player
    assert p.slider.flags == []
    entry = w.messages.find(source="release path")[-1]
    assert entry.level == "info" and "no section below the substrate" in entry.text
    # the same path with a section below the substrate at its middle state
    path = p.path
    j = path.n_states // 2
    dips = list(path.dips)
    dips[j] = np.array([[3.0, 20.0, -0.25]])
    p.show_path(dataclasses.replace(path, dips=tuple(dips)), p._doc)
    f = float(path.fractions[j])
    assert p.slider.flags == [(f, DIP_COLOUR)]
    entry = w.messages.find(source="release path")[-1]
    assert entry.level == "warning" and "below the substrate at 1 fractions" in entry.text
    assert any(d.startswith(f"{f:.4g}:") and "-0.250 mm" in d for d in entry.details)
    assert "1 below" in p.flags_label.text()
    if QGuiApplication.platformName() == "xcb" and os.environ.get("DISPLAY"):
        qtbot.wait(200)
        x = p.slider.tick_x(f)
        # 16 pixels wide: an X image's rows are padded to 4 bytes, which the
        # capture helper does not undo for odd widths at 16 bits a pixel
        top = p.slider.mapToGlobal(QPoint(x - 8, 0))
        img = capture_screen(top.x(), top.y(), 16, p.slider.height())
        col = img[:, 6:11].reshape(-1, 3).astype(int)
        orange = (col[:, 0] > 180) & (col[:, 1] > 90) & (col[:, 1] < 170) & (col[:, 2] < 80)
        assert orange.any(), "no orange tick on the slider at the flagged fraction"


def test_export_gif_from_the_player(player_window, tmp_path):
    imageio = pytest.importorskip("imageio.v3")
    p = player_window.release_player
    gif = tmp_path / "release.gif"
    assert p.export_animation(gif, frames=6) == 6
    assert imageio.imread(gif, index=None).shape[0] == 6
    assert any("6 frames written" in e.text for e in player_window.messages.find("release path"))


def test_another_design_drops_the_path(player_window, qtbot):
    w = player_window
    p = w.release_player
    pts = w._last_result.document
    from studio import workspace

    sp = workspace.sample_points(pts)
    i = sp.movable.index(True)
    w._point_typed(i, sp.points[i][0] + 0.5, sp.points[i][1])
    qtbot.waitUntil(lambda: w.shown_document is w.state.document, timeout=30_000)
    assert p.path is None and not p.slider.isEnabled()
    assert w.view3d.plotter.scalar_bars[BAR_NAME].GetTitle() == BAR_NAME


def test_cancel_stops_the_computation_and_keeps_nothing(make_window, qtbot):
    w = make_window("hemisphere")
    p = w.release_player
    with qtbot.waitSignal(p.computed, timeout=120_000) as sig:
        p.compute()
        assert p.progress is not None
        button = p.progress.findChild(QPushButton)
        assert button is not None and button.text() == "Cancel"
        button.click()
    # the worker stopped (the solver polls the flag every step), not finished and discarded
    assert not sig.args[0].ok and "cancelled" in sig.args[0].error
    assert p.path is None and not p.slider.isEnabled()
    assert "cancelled" in w.statusBar().currentMessage()
    assert p._thread is None
