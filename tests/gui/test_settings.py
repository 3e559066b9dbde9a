"""The Settings dialog: values with units, applied as one undoable change."""

from __future__ import annotations

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QDialogButtonBox

from studio import workspace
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
    s = workspace.settings_of(w.state.document)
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


def test_weights_must_add_up_to_100_percent(make_window, qtbot):
    """90/25/25 % was accepted and inflated δ̄ of an unchanged design by 40 %."""
    w = make_window("hemisphere", solve=False)
    before = w.state.document
    seen = {}

    def try_bad_then_normalise():
        dialog = w.findChild(SettingsDialog)
        ok = dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Ok)
        dialog.w_C.setValue(90.0)
        dialog.w_e3.setValue(25.0)
        dialog.w_e1.setValue(25.0)
        seen["message"] = dialog.weights_message.text()
        seen["ok_enabled"] = ok.isEnabled()
        ok.click()  # disabled: nothing happens
        dialog.accept()  # Enter in a field: refused as well
        seen["still_open"] = dialog.isVisible()
        qtbot.mouseClick(dialog.normalise, Qt.MouseButton.LeftButton)
        seen["scaled"] = dialog.weights_message.text()
        seen["values"] = (dialog.w_C.value(), dialog.w_e3.value(), dialog.w_e1.value())
        ok.click()

    QTimer.singleShot(0, try_bad_then_normalise)
    w.settings_action.trigger()
    assert "add up to 140.0 %, not 100 %" in seen["message"]
    assert not seen["ok_enabled"] and seen["still_open"]
    assert seen["values"] == (64.2, 17.9, 17.9)  # in proportion; the rounding goes to δC
    assert "scaled from 90 / 25 / 25 % to" in seen["scaled"]
    s = workspace.settings_of(w.state.document)
    assert abs(s.w_C + s.w_e3 + s.w_e1 - 1.0) < 1e-9
    assert w.state.document is not before and w.undo_stack.undoText() == "Design settings"


def test_weights_problem_refuses_negative_and_every_field_is_bounded_with_units(make_window):
    from PySide6.QtWidgets import QDoubleSpinBox, QSpinBox

    from studio.gui.settings_dialog import weights_problem

    assert weights_problem(50.0, 25.0, 25.0) is None
    assert "negative" in weights_problem(110.0, -5.0, -5.0)
    assert "not 100 %" in weights_problem(90.0, 25.0, 25.0)
    w = make_window("hemisphere", solve=False)
    dialog = SettingsDialog(workspace.settings_of(w.state.document), w)
    try:
        dimensionless = {dialog.nu, dialog.ratio, dialog.a}
        for box in dialog.findChildren(QDoubleSpinBox) + dialog.findChildren(QSpinBox):
            assert box.minimum() > -1e6 and box.maximum() < 1e7  # bounded
            if isinstance(box, QDoubleSpinBox) and box not in dimensionless:
                assert box.suffix().strip() in {"MPa", "mm", "%"}, box.toolTip()
            assert box.toolTip()
    finally:
        dialog.deleteLater()


def test_weights_message_is_shown_whole(qtbot):
    """The refusal wrapped to two lines in a dialog that did not grow: its second
    line ("not 100 %") was cut in half on screen."""
    from studio.workspace.model import DesignSettings

    dialog = SettingsDialog(DesignSettings())
    qtbot.addWidget(dialog)
    dialog.show()
    qtbot.waitExposed(dialog)
    for value in (90.0, 0.0):  # the refusal, then "scaled from … to …" after normalising
        dialog.w_C.setValue(value if value else 90.0)
        if not value:
            dialog.normalise.click()
        qtbot.wait(50)  # let the layout settle as on screen
        label = dialog.weights_message
        text = label.text()
        assert text
        need = label.heightForWidth(label.contentsRect().width())
        assert label.contentsRect().height() >= need, (text, label.height(), need)
        assert label.visibleRegion().boundingRect().height() >= need


def test_settings_keep_what_the_dialog_does_not_show(make_window):
    """The elastic strain limit is a material field the dialog has no control
    for: applying the dialog's settings must not reset it to the default."""
    import dataclasses

    w = make_window("hemisphere", solve=False)
    doc = w.state.document
    design = doc.design
    custom = dataclasses.replace(design, material=dataclasses.replace(design.material,
                                                                      elastic_strain=0.05))
    doc = dataclasses.replace(doc, design=custom)
    s = dataclasses.replace(workspace.settings_of(doc), E=3000.0)
    out = workspace.with_settings(doc, s)
    assert out.design.material.E == 3000.0
    assert out.design.material.elastic_strain == 0.05
