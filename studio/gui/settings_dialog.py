"""The Settings dialog: material, thickness rule, discretization, error weights.

It edits a :class:`DesignSettings` (plain data); the main window turns the
accepted value into a new design document through one undoable command.
Units are in every label: mm, MPa, %.
"""

from __future__ import annotations

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from studio.gui.model import DesignSettings

__all__ = ["DesignSettings", "SettingsDialog"]


def _spin(lo: float, hi: float, value: float, decimals: int, suffix: str,
          step: float = 1.0) -> QDoubleSpinBox:
    box = QDoubleSpinBox()
    box.setRange(lo, hi)
    box.setDecimals(decimals)
    box.setSingleStep(step)
    box.setSuffix(suffix)
    box.setValue(value)
    return box


class SettingsDialog(QDialog):
    """Modal editor of :class:`DesignSettings`."""

    def __init__(self, settings: DesignSettings, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Design settings")
        s = settings
        self.E = _spin(1.0, 1e6, s.E, 1, " MPa", 100.0)
        self.nu = _spin(-0.99, 0.499, s.nu, 3, "", 0.01)
        self.rule = QComboBox()
        self.rule.addItem("t = Ls / ratio", "ratio")
        self.rule.addItem("fixed thickness", "fixed")
        self.rule.setCurrentIndex(0 if s.thickness_rule == "ratio" else 1)
        self.ratio = _spin(10.0, 1e5, s.thickness_ratio, 0, "", 50.0)
        self.thickness = _spin(0.001, 10.0, s.thickness, 3, " mm", 0.01)
        self.rule.currentIndexChanged.connect(self._rule_changed)
        self.n = QSpinBox(minimum=2, maximum=32, value=s.n_ribbons)
        self.a = _spin(0.0, 0.49, s.central_fraction, 3, "", 0.01)
        self.elements = QSpinBox(minimum=4, maximum=400, value=s.elements)
        self.w_C = _spin(0.0, 100.0, 100 * s.w_C, 1, " %", 5.0)
        self.w_e3 = _spin(0.0, 100.0, 100 * s.w_e3, 1, " %", 5.0)
        self.w_e1 = _spin(0.0, 100.0, 100 * s.w_e1, 1, " %", 5.0)

        material = QGroupBox("Material")
        f = QFormLayout(material)
        f.addRow("Young's modulus E", self.E)
        f.addRow("Poisson's ratio ν", self.nu)
        f.addRow("Thickness rule", self.rule)
        f.addRow("Ls / t ratio", self.ratio)
        f.addRow("Thickness t", self.thickness)
        layout_box = QGroupBox("Central discretization")
        f = QFormLayout(layout_box)
        f.addRow("Ribbons n", self.n)
        f.addRow("Central fraction a (of Ls)", self.a)
        f.addRow("Elements per ribbon", self.elements)
        weights = QGroupBox("Error weights of δ̄")
        f = QFormLayout(weights)
        f.addRow("δC", self.w_C)
        f.addRow("δe3*", self.w_e3)
        f.addRow("δe1*", self.w_e1)

        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        for w in (material, layout_box, weights, buttons):
            layout.addWidget(w)
        self._rule_changed()

    def _rule_changed(self) -> None:
        fixed = self.rule.currentData() == "fixed"
        self.ratio.setEnabled(not fixed)
        self.thickness.setEnabled(fixed)

    def value(self) -> DesignSettings:
        return DesignSettings(
            E=self.E.value(),
            nu=self.nu.value(),
            thickness_rule=str(self.rule.currentData()),
            thickness_ratio=self.ratio.value(),
            thickness=self.thickness.value(),
            n_ribbons=self.n.value(),
            central_fraction=self.a.value(),
            elements=self.elements.value(),
            w_C=self.w_C.value() / 100.0,
            w_e3=self.w_e3.value() / 100.0,
            w_e1=self.w_e1.value() / 100.0,
        )
