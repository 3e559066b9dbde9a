"""The width-profile editor (issue 12): handles along ribbon 0 dragged live,
the closed-form "Moment profile" button, refusals in one line, the sandwich's
thin layer in 3D and the real precursor outline -- driven through the real
widgets, and the handles and the thin layer read back from the X screen."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gui_helpers import drag, record_critical, save_shot
from PySide6.QtCore import Qt

from studio import workspace
from studio.gui.layout_view import to_scene


def _drag_control(w, control: int, value: float, half: int = -1, steps: int = 8) -> None:
    """Drag width handle ``control`` with the mouse to where w-bar = ``value``."""
    ed = w.width_editor
    h = ed.handle_of(control, half)
    target = h.anchor + value * ed.height * h.normal
    lv = w.layout_view
    start = ed.handle_view_pos(control, half)
    end = lv.mapFromScene(to_scene(*target))
    drag(lv.viewport(), start, end, steps=steps)


def test_dragging_a_width_handle_profiles_the_design_live_with_one_undo_step(make_window, qtbot):
    w = make_window("hemisphere")
    ed = w.width_editor
    assert ed.shown and w.width_bar.isVisible()
    assert w.state.document.design.width_profile is None
    k = w.width_bar.k_spin.value()
    assert len(ed.values) == k and np.all(ed.values == 1.0)
    uniform_delta = w._last_result.errors["delta"]
    assert not w.view3d.thin_layer_shown  # no width variables: no thin layer
    applied = []
    w.liveApplied.connect(applied.append)

    _drag_control(w, 2, 0.5)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    profile = w.state.document.design.width_profile
    assert profile is not None and len(profile) == k
    assert abs(profile[2] - 0.5) < 0.03, profile  # the offset is w-bar (pixel rounding)
    np.testing.assert_allclose(np.delete(profile, 2), 1.0)
    # several live solves during the drag, the last of the released design
    assert len(applied) >= 3
    assert applied[-1].document is w.state.document
    assert w._last_result.errors["delta"] != uniform_delta
    assert w.readout.labels["delta"].text().endswith("%")
    # the mirror on the R half moved with it, on screen too
    mirror = ed.handle_of(2, +1)
    assert abs(mirror.value_at(mirror.pos().x(), -mirror.pos().y()) - profile[2]) < 1e-6
    # a profiled design is a sandwich: its thin layer is drawn at eq. 8's width
    assert w.view3d.thin_layer_shown
    r = w._last_result.ribbons[0]
    assert r.width_full is not None and np.all(r.width_full >= r.width - 1e-9)
    assert np.max(r.width_full - r.width) > 0.5  # mm: the thick ribbon is narrower
    save_shot(w, "width_profile_after_drag")

    assert w.undo_stack.count() == 1  # the drag is one step
    w.undo_action.trigger()
    assert w.state.document.design.width_profile is None
    np.testing.assert_allclose(ed.values, 1.0)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    assert not w.view3d.thin_layer_shown
    w.redo_action.trigger()
    assert w.state.document.design.width_profile == profile
    assert abs(ed.values[2] - profile[2]) < 1e-9


def test_k_resamples_the_profile_and_uniform_removes_it(make_window, qtbot):
    w = make_window("hemisphere")
    _drag_control(w, 1, 0.6)
    before = w.state.document.design.width_profile
    w.width_bar.k_spin.setValue(9)
    after = w.state.document.design.width_profile
    assert len(after) == 9 and len(w.width_editor.values) == 9
    # the same PCHIP curve at the new controls
    from studio.design.width import profile_width

    u = np.linspace(0.0, 1.0, 9)
    np.testing.assert_allclose(after, profile_width(1.0 + u, 2.0, before), atol=1e-12)
    w.width_bar.uniform_button.click()
    assert w.state.document.design.width_profile is None
    assert w.undo_stack.count() == 3


def test_moment_button_sets_the_closed_form_profile(make_window, qtbot):
    from studio.design.profile import moment_profile

    w = make_window("hemisphere")
    uniform_delta = w._last_result.errors["delta"]
    doc = w.state.document
    w.width_bar.k_spin.setValue(6)
    with qtbot.waitSignal(w.profileComputed, timeout=60_000) as sig:
        qtbot.mouseClick(w.width_bar.moment_button, Qt.MouseButton.LeftButton)
    assert sig.args[0].ok, sig.args[0].error
    expected = moment_profile(doc.design, workspace.surface_of(doc), 6)
    assert w.state.document.design.width_profile == pytest.approx(expected, abs=1e-12)
    np.testing.assert_allclose(w.width_editor.values, expected)
    assert w.undo_stack.count() == 1
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    moment_delta = w._last_result.errors["delta"]
    print(f"hemisphere delta-bar: uniform {100 * uniform_delta:.3f} %, "
          f"moment profile (k = 6) {100 * moment_delta:.3f} %")
    # the closed form is the stiffness profile the meridian needs: it must beat eq. 8
    assert moment_delta < uniform_delta
    assert w.width_bar.info.full_text.startswith("w̄ joint → end: ")


def test_a_refused_moment_profile_is_one_line_not_a_traceback(make_window, qtbot):
    w = make_window("hemisphere")
    doc = w.state.document
    # A off the straight meridian: ribbon 0 leaves its vertical plane, where the
    # moment balance EI kappa = M0 - P X does not hold
    i = [h.name for h in w.layout_view.handles].index("A")
    y, z = workspace.sample_points(doc).points[i]
    w._point_typed(i, y + 6.0, z)
    assert w.state.document is not doc
    count = w.undo_stack.count()
    with qtbot.waitSignal(w.profileComputed, timeout=60_000) as sig:
        w.width_bar.moment_button.click()
    assert not sig.args[0].ok
    status = w.statusBar().currentMessage()
    assert status.startswith("width profile refused: ")
    assert "\n" not in status and "Traceback" not in status and "studio." not in status
    entries = [e for e in w.messages.entries if e.source == "width profile"]
    assert entries and entries[-1].text == status
    assert not any("Traceback" in e.text or any("Traceback" in d for d in e.details)
                   for e in w.messages.entries)
    assert w.undo_stack.count() == count  # nothing changed
    assert w.state.document.design.width_profile is None


def test_a_project_with_a_bad_width_profile_is_refused_in_one_line(make_window, tmp_path,
                                                                  monkeypatch):
    w = make_window("hemisphere")
    doc = workspace.with_width_profile(w.state.document, (1.0, 0.7, 0.5))
    data = json.loads(workspace.document_to_json(doc))
    data["strategy"]["width_profile"] = [1.0, 1.7, 0.5]  # w-bar above 1
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    shown = record_critical(monkeypatch)
    before = w.state.document
    assert not w.open_path(path)
    assert len(shown) == 1 and "width_profile" in shown[0] and "Traceback" not in shown[0]
    assert len(shown[0].splitlines()) == 2  # "Cannot open bad.json:" and the one reason
    assert w.state.document is before


def test_the_precursor_is_drawn_as_cut_with_its_thin_layer(make_window, qtbot):
    w = make_window("hemisphere")
    lv = w.layout_view
    thick_uniform, thin_uniform = lv.precursor_cut()
    assert len(thick_uniform) == 1 and thin_uniform == []  # one part, no thin layer
    _drag_control(w, 4, 0.4)  # the bonded end narrowed
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    w.precursor_toggle.setChecked(True)
    assert not w.width_editor.shown  # the handles belong to the layout, not the precursor
    thick, thin = lv.precursor_cut()
    assert len(thick) == 1 and len(thin) == 1
    from shapely.geometry import Polygon

    a_thick, a_thin = Polygon(thick[0]).area, Polygon(thin[0]).area
    a_uniform = Polygon(thick_uniform[0]).area
    # narrower ribbons: the thick film loses n times the integral of w - w'
    # (the profile's own widths), the thin layer keeps eq. 8's full width
    r = w._last_result.ribbons[0]
    Ls = float(np.linalg.norm(np.diff(w._last_result.target_3d[0], axis=0), axis=1).sum())
    S = np.linspace(0.0, Ls, len(r.width))
    lost = 8 * float(np.sum(0.5 * np.diff(S) * ((r.width_full - r.width)[1:]
                                               + (r.width_full - r.width)[:-1])))
    assert lost > 100.0  # mm^2: a real narrowing
    assert a_uniform - a_thick == pytest.approx(lost, rel=0.03)
    assert a_thin == pytest.approx(a_uniform, rel=0.01)
    save_shot(w, "width_profile_precursor")
    w.precursor_toggle.setChecked(False)
    assert w.width_editor.shown


def test_caged_designs_have_no_width_editor(make_window):
    w = make_window("ellipsoid")
    assert not w.width_bar.isVisible()
    assert not w.width_editor.shown


# ---------------------------------------------------------------------------
# on the X screen


def _purple(img: np.ndarray) -> np.ndarray:
    """Pixels of the editor's purple (#7a2aa8), as the screen has them."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (abs(r - 0x7A) < 30) & (abs(g - 0x2A) < 30) & (abs(b - 0xA8) < 30)


def test_width_handles_and_thin_layer_on_the_x_screen(make_window, qtbot):
    from PySide6.QtGui import QGuiApplication
    from test_screen import capture_widget, changed_share, drawn, save_png, wait_for_screen

    if QGuiApplication.platformName() != "xcb":
        pytest.skip("reads the X screen: needs the xcb platform (Xvfb)")
    w = make_window("hemisphere")
    lv = w.layout_view
    ed = w.width_editor
    img = wait_for_screen(qtbot, lv.viewport(), lambda im: _purple(im).sum() > 50)
    save_png(img, "screen_width_handles_before.png")
    p = ed.handle_view_pos(3)
    box = img[p.y() - 4: p.y() + 5, p.x() - 8: p.x() + 9]
    assert _purple(box).sum() >= 6, "no width handle on the screen where the editor put it"

    before3d = wait_for_screen(qtbot, w.view3d, drawn)
    _drag_control(w, 3, 0.3)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    img2 = capture_widget(lv.viewport())
    save_png(img2, "screen_width_handles_after.png")
    q = ed.handle_view_pos(3)
    assert (q - p).manhattanLength() > 10
    box = img2[q.y() - 4: q.y() + 5, q.x() - 8: q.x() + 9]
    assert _purple(box).sum() >= 6, "the dragged handle is not where the screen shows it"
    # the thin layer is on the screen, and the toggle takes it off
    on = wait_for_screen(qtbot, w.view3d, lambda im: changed_share(before3d, im) > 0.01)
    save_png(on, "screen_thin_layer_on.png")
    w.thin_layer_action.setChecked(False)
    off = wait_for_screen(qtbot, w.view3d, lambda im: changed_share(on, im) > 0.002)
    save_png(off, "screen_thin_layer_off.png")
    share = changed_share(on, off)
    assert share > 0.002, f"hiding the thin layer changed {100 * share:.3f} % of the 3D pane"
    w.thin_layer_action.setChecked(True)
    again = wait_for_screen(qtbot, w.view3d, lambda im: changed_share(on, im) < 0.002)
    assert changed_share(on, again) < 0.002


def test_width_drag_on_the_live_process_at_60_hz(make_window, qtbot):
    """A scripted 60 Hz drag of a width handle with the real live-solve process:
    the shape follows during the drag, the released profile is the one solved
    last, one undo step; prints the update rate (not asserted: shared cores)."""
    import time

    from gui_helpers import _send
    from PySide6.QtCore import QPoint, QTimer
    from PySide6.QtGui import QMouseEvent

    w = make_window("hemisphere", synchronous=False)
    # the child's first solve may compile or load the solver's kernels: minutes on
    # a loaded 2-core machine
    qtbot.waitUntil(lambda: w._last_result is not None and not w.live.busy, timeout=300_000)
    ed, lv = w.width_editor, w.layout_view
    start = ed.handle_view_pos(2)
    along = lv.mapFromScene(to_scene(*(ed.handle_of(2).anchor))) - start  # towards w-bar 0
    left = Qt.MouseButton.LeftButton
    applied, solve_s, warm = [], [], []
    w.liveApplied.connect(lambda r: (applied.append(time.perf_counter()),
                                     solve_s.append(r.solve_seconds), warm.append(r.warm)))
    _send(lv.viewport(), QMouseEvent.Type.MouseButtonPress, start, left, left)
    steps, state = 60, {"k": 0}
    timer = QTimer()
    timer.setInterval(16)

    def step():
        state["k"] += 1
        f = 0.6 * np.sin(np.pi * state["k"] / (2 * steps))  # to w-bar ~0.4, smoothly
        pos = start + QPoint(round(f * along.x()), round(f * along.y()))
        _send(lv.viewport(), QMouseEvent.Type.MouseMove, pos, Qt.MouseButton.NoButton, left)
        if state["k"] >= steps:
            timer.stop()
            _send(lv.viewport(), QMouseEvent.Type.MouseButtonRelease, pos, left,
                  Qt.MouseButton.NoButton)

    t0 = time.perf_counter()
    timer.timeout.connect(step)
    timer.start()
    qtbot.waitUntil(lambda: not timer.isActive(), timeout=60_000)
    seconds = time.perf_counter() - t0
    # (the result's document is the child's copy: the request's is the window's own)
    qtbot.waitUntil(lambda: w.shown_document is w.state.document and not w.live.busy,
                    timeout=60_000)
    during = [t for t in applied if t <= t0 + seconds]
    print(f"\nwidth-handle drag {seconds:.2f} s at 60 Hz: {len(during) / seconds:.1f} "
          f"updates/s, {w.live.computed_count} computed, {w.live.stale_count} stale dropped, "
          f"mean solve {1000 * np.mean(solve_s):.0f} ms, {sum(warm)} of {len(warm)} warm")
    assert during, "no live update reached the window during the drag"
    profile = w.state.document.design.width_profile
    assert profile is not None and 0.3 < profile[2] < 0.5
    assert w.undo_stack.count() == 1


def test_file_export_of_a_profiled_design_cuts_the_sandwich(make_window, qtbot, tmp_path):
    import ezdxf

    w = make_window("hemisphere")
    assert "wide enough for wedges" in w.width_bar.cut.full_text
    _drag_control(w, 4, 0.03)  # the bonded end narrowed to the min_width clip
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    # the bar says so before the export does
    cut = w.width_bar.cut.full_text
    assert cut.startswith("narrowest cut 0.50 mm; ends 0.50 mm") and "16 end(s)" in cut
    assert cut in w.width_bar.cut.toolTip()
    out = tmp_path / "fab"
    with qtbot.waitSignal(w.exportFinished, timeout=240_000) as done:
        w.export_to(out)
    outcome = done.args[0]
    assert outcome.ok, outcome.error
    dxf = ezdxf.readfile(out / "precursor.dxf")
    assert len(dxf.modelspace().query('LWPOLYLINE[layer=="CUT_THIN"]')) >= 1
    assert (out / "precursor_thin.dxf").exists()
    report = json.loads((out / "report.json").read_text())
    m = report["manufacturing"]
    assert m["width_profile"] == pytest.approx(list(w.state.document.design.width_profile))
    assert m["min_width"] == pytest.approx(0.5)  # clipped at the default min_width
    assert not any(e["wide_enough"] for e in m["ends"])
    assert "narrow bonded end" in w.statusBar().currentMessage()


def test_cancelling_the_moment_profile_changes_nothing(make_window, qtbot):
    w = make_window("hemisphere")
    doc = w.state.document
    with qtbot.waitSignal(w.profileComputed, timeout=60_000):
        w.width_bar.moment_button.click()
        assert w._profile_progress is not None
        w._profile_progress.cancel()  # the dialog's Cancel button
    assert w.state.document is doc and w.undo_stack.count() == 0
    assert "cancelled" in w.statusBar().currentMessage()
    assert w._profile_thread is None and w._profile_progress is None
