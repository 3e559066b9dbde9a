"""At 1280 × 720 every dock's content is laid out, not piled up: no widget
overlaps a sibling and no label's text is cut; tooltips on every field."""

from __future__ import annotations

import pytest
from gui_helpers import save_shot
from PySide6.QtWidgets import (
    QAbstractButton,
    QAbstractSpinBox,
    QCheckBox,
    QComboBox,
    QLabel,
    QLineEdit,
    QWidget,
)


def _visible_children(widget: QWidget) -> list[QWidget]:
    return [c for c in widget.findChildren(QWidget, options=_direct())
            if c.isVisible() and not c.isWindow()]


def _direct():
    from PySide6.QtCore import Qt

    return Qt.FindChildOption.FindDirectChildrenOnly


def _overlaps(root: QWidget) -> list[str]:
    """Pairs of visible sibling widgets whose rectangles intersect, under ``root``."""
    found = []
    stack = [root]
    while stack:
        w = stack.pop()
        kids = _visible_children(w)
        for i, a in enumerate(kids):
            for b in kids[i + 1:]:
                inter = a.geometry().intersected(b.geometry())
                if inter.width() > 1 and inter.height() > 1:
                    found.append(f"{type(a).__name__}({a.objectName() or _text(a)}) over "
                                 f"{type(b).__name__}({b.objectName() or _text(b)}) in "
                                 f"{type(w).__name__}({w.objectName()})")
        stack += kids
    return found


def _text(w: QWidget) -> str:
    text = getattr(w, "text", None)
    return text()[:30] if callable(text) else ""


def _cut_labels(root: QWidget) -> list[str]:
    """Labels and buttons whose one-line text is wider than the widget."""
    cut = []
    for w in root.findChildren(QWidget):
        if not w.isVisible() or not w.visibleRegion().boundingRect().width():
            continue
        if isinstance(w, QLabel) and not w.wordWrap() and w.text() and "<" not in w.text():
            need = w.fontMetrics().horizontalAdvance(w.text())
            if need > w.contentsRect().width() + 1:
                cut.append(f"label {w.text()!r}: {need} px in {w.contentsRect().width()}")
        elif isinstance(w, QAbstractButton) and w.text():
            need = w.fontMetrics().horizontalAdvance(w.text().replace("&", ""))
            if need > w.width():
                cut.append(f"button {w.text()!r}: {need} px in {w.width()}")
    return cut


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)])
def test_docks_fit_without_overlap_or_cut_text(make_window, qtbot, size):
    w = make_window("hemisphere")
    w.resize(*size)
    qtbot.waitUntil(lambda: (w.width(), w.height()) == size, timeout=5000)
    qtbot.wait(100)  # let the layouts settle
    for name, dock in w.docks.items():
        assert dock.isVisible(), name
        assert not _overlaps(dock.widget()), (name, _overlaps(dock.widget()))
        assert not _cut_labels(dock.widget()), (name, _cut_labels(dock.widget()))
    # "Apply best" sits under the chart, not over the settings rows
    panel = w.optimize_panel
    apply_top = panel.apply_button.mapTo(panel, panel.apply_button.rect().topLeft()).y()
    chart_bottom = panel.chart_view.mapTo(panel, panel.chart_view.rect().bottomLeft()).y()
    rows_bottom = panel.refine.mapTo(panel, panel.refine.rect().bottomLeft()).y()
    assert apply_top >= chart_bottom >= rows_bottom
    # the chart keeps room for its axes and legend, and the 3D view a usable share
    assert panel.chart_view.height() >= 200 and panel.chart_view.width() >= 220
    assert w.view3d.width() >= 400 and w.view3d.height() >= 400
    save_shot(w, f"10_window_{size[0]}x{size[1]}")


def test_every_field_has_a_tooltip_with_its_meaning(make_window):
    from studio import workspace
    from studio.gui.settings_dialog import SettingsDialog

    w = make_window("hemisphere", solve=False)
    dialog = SettingsDialog(workspace.settings_of(w.state.document), w)
    try:
        roots = [w.optimize_panel, w.readout, w.surface_panel.expression, w.point_editor,
                 dialog]
        fields = (QAbstractSpinBox, QLineEdit, QComboBox, QCheckBox)
        for root in roots:
            for field in root.findChildren(QWidget):
                inner = isinstance(field.parent(), QAbstractSpinBox | QComboBox)
                if isinstance(field, fields) and not inner:  # not a spin box's own line edit
                    assert len(field.toolTip()) > 15, (type(root).__name__,
                                                      field.objectName(), _text(field))
        for key, label in w.readout.labels.items():
            assert len(label.toolTip()) > 20, key
        assert "%" in w.readout.labels["delta_C"].toolTip()
        assert "MPa" in dialog.E.toolTip() and "mm" in dialog.thickness.toolTip()
        assert "processes" in w.optimize_panel.workers.toolTip()
        assert "mm" in w.point_editor.rows[1][1].toolTip()
    finally:
        dialog.deleteLater()
