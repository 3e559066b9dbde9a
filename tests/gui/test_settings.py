"""The Settings dialog: values with units, applied as one undoable change."""

from __future__ import annotations

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QDialogButtonBox

from studio.gui import core
from studio.gui.settings_dialog import SettingsDialog


def test_settings_dialog_edits_design_and_undo(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    before = w.state.document

    def fill_and_accept():
        dialog = w.findChild(SettingsDialog)
        assert dialog is not None and dialog.isVisible()
        assert dialog.E.suffix() == " MPa" and dialog.thickness.suffix() == " mm"
        assert dialog.w_C.suffix() == " %"
        dialog.n.setValue(6)
        dialog.E.setValue(3000.0)
        dialog.a.setValue(0.1)
        dialog.rule.setCurrentIndex(1)  # fixed thickness
        dialog.thickness.setValue(0.075)
        dialog.w_C.setValue(60.0)
        dialog.w_e3.setValue(20.0)
        dialog.w_e1.setValue(20.0)
        dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Ok).click()

    QTimer.singleShot(0, fill_and_accept)  # the dialog is modal: act from inside its loop
    w.settings_action.trigger()
    s = core.settings_of(w.state.document)
    assert (s.n_ribbons, s.E, s.central_fraction) == (6, 3000.0, 0.1)
    assert s.thickness_rule == "fixed" and s.thickness == 0.075
    assert (s.w_C, s.w_e3, s.w_e1) == (0.6, 0.2, 0.2)
    assert len(w.layout_view._line_items) == 6  # six ribbons drawn
    assert w.undo_stack.undoText() == "Design settings"
    w.undo_action.trigger()
    assert w.state.document == before
    assert len(w.layout_view._line_items) == 8


def test_settings_dialog_cancel_changes_nothing(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    before = w.state.document

    def cancel():
        dialog = w.findChild(SettingsDialog)
        dialog.n.setValue(4)
        dialog.reject()

    QTimer.singleShot(0, cancel)
    w.settings_action.trigger()
    assert w.state.document is before and w.undo_stack.count() == 0
