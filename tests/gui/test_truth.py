"""One truth on screen: the layout, 3D view, Errors panel and the saved file
describe the same design, failures are shown as failures, undo/redo redraws."""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import drag
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFileDialog

from studio import workspace
from studio.gui.layout_view import to_scene

FAIL_AT = (24.0, -5.0)  # A near the rim, off its ribbon's line: the centroid leaves D


def _handles(w):
    return np.array([h.yz for h in w.layout_view.handles])


def _points(doc):
    return workspace.sample_points(doc).points


def _keys(qtbot, w, key, modifiers):
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=5000)  # shortcuts go to the active window
    w.layout_view.setFocus()
    qtbot.keyClick(w.layout_view, key, modifiers)


def _assert_screen_is_document(w):
    """Layout handles, numeric entry, and the design drawn are the document's."""
    doc = w.state.document
    np.testing.assert_allclose(_handles(w), _points(doc), atol=1e-6)
    ybox = w.point_editor.rows[1][1]
    zbox = w.point_editor.rows[1][2]
    np.testing.assert_allclose([ybox.value(), zbox.value()], _points(doc)[1], atol=0.006)
    assert w.shown_document is doc


def _settle(qtbot, w):
    """Wait until the live solve has drawn the current document."""
    qtbot.waitUntil(lambda: w.shown_document is w.state.document and not w.live.busy,
                    timeout=60_000)


@pytest.mark.parametrize("synchronous", [True, False], ids=["in-process", "live-process"])
def test_drag_to_failure_undo_redo_save_reopen_is_what_was_on_screen(
        make_window, qtbot, tmp_path, monkeypatch, synchronous):
    w = make_window("hemisphere", synchronous=synchronous)
    _settle(qtbot, w)
    y0, z0 = _points(w.state.document)[1]
    # a first good move, then a drag that ends in a design that cannot be built
    w._drag_started(1)
    w._point_moved(1, y0 + 2.0, z0)
    w._drag_finished(1)
    good = w.state.document
    _settle(qtbot, w)
    assert not w.readout.failed
    # the failing move is a real mouse drag on the layout's viewport
    lv = w.layout_view
    end = lv.mapFromScene(to_scene(*FAIL_AT))
    drag(lv.viewport(), lv.handle_view_pos(1), end, steps=12)
    failed = w.state.document
    assert np.hypot(*(_points(failed)[1] - FAIL_AT)) < 1.0  # within a pixel or so
    _settle(qtbot, w)
    assert w.readout.failed, w.readout.status.text()
    _assert_screen_is_document(w)
    # one drag, one failure in Messages: the released design's re-solve logged it twice
    assert len([e for e in w.messages.find("solve") if "leaves D" in e.text]) == 1

    ctrl, shift = Qt.KeyboardModifier.ControlModifier, Qt.KeyboardModifier.ShiftModifier
    _keys(qtbot, w, Qt.Key.Key_Z, ctrl)
    assert w.state.document is good
    _settle(qtbot, w)
    _assert_screen_is_document(w)
    assert not w.readout.failed and w.readout.labels["delta"].text().endswith("%")
    assert w.view3d._ribbon_actor is not None

    _keys(qtbot, w, Qt.Key.Key_Z, ctrl | shift)
    assert w.state.document is failed
    _settle(qtbot, w)
    _assert_screen_is_document(w)  # the view follows the redone design...
    assert w.readout.failed  # ...and shows it failed, not the undone one's numbers
    assert w.view3d._ribbon_actor is None
    assert w.undo_action.text().endswith("Move A")

    # Save as "good" (no extension): good.json, holding the design on screen
    typed = tmp_path / "good"
    monkeypatch.setattr(QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(typed), "Buckle Studio project "
                                                                  "(*.json)")))
    w.save_as_action.trigger()
    saved = tmp_path / "good.json"
    assert saved.exists() and not typed.exists()
    on_screen = _handles(w)

    w2 = make_window(None)
    assert w2.open_path(saved)
    _settle(qtbot, w2)
    assert w2.state.document == failed
    np.testing.assert_allclose(_points(w2.state.document), on_screen, atol=1e-6)
    np.testing.assert_allclose(_handles(w2), on_screen, atol=1e-6)
    assert w2.readout.failed  # reopened, it is shown failed again, never as another design


def test_surface_the_strategy_cannot_design_is_shown_failed_not_as_the_old_one(
        make_window, tmp_path):
    """Opened by name (command line, project file), a surface its strategy
    cannot design (eq. 27 as printed, without the preset's plane, never
    reaches the platform, so no slice can bond to it) is not drawn with the
    previous surface's numbers, target lines or arms."""
    from studio.design.document import DesignDocument
    from studio.design.sliced import SlicedDesign

    printed = {k: v for k, v in workspace.preset_spec("general-27").items() if k != "plane"}
    path = tmp_path / "eq27-printed.project.json"
    path.write_text(DesignDocument(design=SlicedDesign(surface=printed)).to_json())
    w = make_window("hemisphere")
    assert w.readout.labels["delta"].text().endswith("%")
    w.load_initial(str(path))
    assert workspace.surface_key(w.state.document) != "hemisphere"
    assert w.readout.failed
    assert "never meets the assembly plane x = 0" in w.readout.status.text()
    assert w.readout.labels["delta"].text() == "–"
    assert w.view3d._ribbon_actor is None and w.view3d._target_actor is None
    assert w.layout_view._line_items == []
    # the Expression tab shows the loaded surface's own x, not the hemisphere's F
    x = w.surface_panel.expression.fields["parametric"]["x"].text()
    assert x == printed["x"]
    assert "scaled by 25" in w.surface_panel.expression.message.text()


def test_stale_numbers_are_marked_until_the_new_design_is_solved(make_window, qtbot):
    """With the real live-solve process: between an edit and its result the
    numbers on screen are of the design before, and say so."""
    w = make_window("hemisphere", synchronous=False)
    qtbot.waitUntil(lambda: w.shown_document is w.state.document and not w.live.busy,
                    timeout=60_000)
    assert not w.readout.stale and w.readout.labels["delta"].text().endswith("%")
    y, z = _points(w.state.document)[1]
    w._point_typed(1, y + 1.5, z)  # typed in the numeric entry: one undoable move
    assert w.undo_stack.count() == 1
    assert w.readout.stale  # the result is still in the other process
    assert "stale" in w.readout.status.text()
    assert all("#909090" in label.styleSheet() for label in w.readout.labels.values())
    qtbot.waitUntil(lambda: w.shown_document is w.state.document and not w.live.busy,
                    timeout=60_000)
    assert not w.readout.stale and not w.readout.status.isVisible()
    assert w.readout.labels["delta"].text().endswith("%")


def test_a_slow_solve_shows_the_busy_indicator(make_window, qtbot):
    """A change the live process cannot warm-start (more elements): a full
    solve of over a second; the status bar shows it is still running, then not.
    (The 8-ribbon framework at 240 elements a ribbon: a hemisphere ribbon of
    200 elements now solves in less than the indicator's delay.)"""
    from dataclasses import replace

    w = make_window("ellipsoid", synchronous=False)
    qtbot.waitUntil(lambda: w.shown_document is w.state.document and not w.live.busy,
                    timeout=60_000)
    assert not w.busy_bar.isVisible()
    w.apply_settings(replace(workspace.settings_of(w.state.document), elements=240))
    qtbot.waitUntil(w.busy_bar.isVisible, timeout=5000)
    assert w.live.busy and w.busy_bar.maximum() == 0  # indeterminate
    qtbot.waitUntil(lambda: not w.live.busy, timeout=60_000)
    assert not w.busy_bar.isVisible()
    assert w.shown_document is w.state.document


def test_sample_point_typed_in_mm_is_one_undo_step_and_outside_d_is_refused(
        make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    _, ybox, zbox = w.point_editor.rows[1]
    messages = []
    w.statusBar().messageChanged.connect(messages.append)

    def type_into(box, text):
        box.setFocus()
        box.lineEdit().selectAll()
        qtbot.keyClicks(box.lineEdit(), text)
        qtbot.keyClick(box.lineEdit(), Qt.Key.Key_Return)

    type_into(ybox, "30")  # the rim is at 25 mm
    assert any("A = (30.00, -12.50) mm is outside the domain D" in m for m in messages)
    assert w.undo_stack.count() == 0 and abs(ybox.value()) < 1e-9
    type_into(ybox, "3.5")
    assert w.undo_stack.count() == 1 and w.undo_stack.undoText() == "Move A"
    np.testing.assert_allclose(_points(w.state.document)[1], (3.5, -12.5))
    np.testing.assert_allclose(w.layout_view.handles[1].yz, (3.5, -12.5))
    type_into(zbox, "-10")
    assert w.undo_stack.count() == 2  # each typed value is its own step, unlike a drag
    w.undo_action.trigger()
    assert abs(zbox.value() + 12.5) < 1e-9 and abs(ybox.value() - 3.5) < 1e-9


def test_a_drag_logs_each_failure_once_even_when_the_reasons_alternate(make_window):
    """Along the rim the reason switched between 'the flat ribbon's inner edge …'
    and 'centroid line leaves D …': every switch back logged the same one again."""
    w = make_window("hemisphere")
    inner_edge = (11.889, -18.479)  # the ribbon's inner edge fails here, not the line
    w._drag_started(1)
    for yz in (inner_edge, FAIL_AT, inner_edge, FAIL_AT):
        w._point_moved(1, *yz)
    w._drag_finished(1)
    texts = [e.text for e in w.messages.find("solve")]
    assert len(texts) == len(set(texts)) == 2, texts
    assert any("leaves D" in t for t in texts) and any("inner edge" in t for t in texts)
    # a new drag to the same place is a new edit: its failure is logged again
    w._drag_started(1)
    w._point_moved(1, *inner_edge)
    w._drag_finished(1)
    assert len(w.messages.find("solve")) == 3
