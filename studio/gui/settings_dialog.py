"""The Settings dialog: material, thickness rule, discretization, error weights.

It edits a :class:`DesignSettings` (plain data); the main window turns the
accepted value into a new design document through one undoable command.
Units are in every label: mm, MPa, %. Every number is bounded by its spin
box; the error weights must add up to 100 % (δ̄ is a weighted mean: weights
of 90/25/25 % would inflate every δ̄ by 40 %): OK stays disabled and the
dialog says why until they do, and "Make them add up to 100 %" scales them
proportionally, saying so.

"Run on" is not the design's: where optimisations evaluate (this machine, or a
Dask scheduler, docs/cluster.md) is kept in the studio's settings (the main
window's QSettings, ``optimize/scheduler``) and given to the Optimize panel.
"""

from __future__ import annotations

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QLabel,
    QLineEdit,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from studio.workspace.model import DesignSettings

__all__ = ["DesignSettings", "SettingsDialog", "weights_problem"]

WEIGHT_TOLERANCE = 0.05  # percentage points: the boxes show one decimal

#: what each setting means, with units (its tooltip)
TIPS = {
    "E": "Young's modulus of the ribbon material, MPa (polyimide ≈ 2500 MPa)",
    "nu": "Poisson's ratio of the ribbon material (dimensionless, −0.99…0.499)",
    "rule": "how the ribbon thickness t is chosen: a fraction of the ribbon length Ls, or a "
            "fixed value in mm",
    "ratio": "t = Ls / ratio: the ribbon length over its thickness (dimensionless)",
    "thickness": "fixed ribbon thickness t, mm",
    "n": "number of ribbons n through O (central: spaced by 2π/n; caged: the straight "
         "layout at π/n, another n restarts its layout)",
    "a": "central fraction a: the ribbon has a uniform width over |S − Ls/2| < a·Ls "
         "(a fraction of Ls, 0…0.49)",
    "elements": "beam elements per ribbon in the assembly solve: more is slower and finer",
    "w_C": "weight of δC in δ̄, %; the three weights add up to 100 %",
    "w_e3": "weight of δe3* in δ̄, %; the three weights add up to 100 %",
    "w_e1": "weight of δe1* in δ̄, %; the three weights add up to 100 %",
}


#: the studio's setting of where optimisations evaluate (shared with the Optimize panel)
SCHEDULER_KEY = "optimize/scheduler"
SCHEDULER_TIP = ("where the Optimize panel's runs evaluate their designs: empty for this "
                 "machine's worker processes, or a running Dask scheduler (tcp://HOST:8786); "
                 "the same seed gives the same result either way (docs/cluster.md)")


def weights_problem(w_C: float, w_e3: float, w_e1: float) -> str | None:
    """Why weights (in %) are not a weighted mean: negative, or not summing to 100 %."""
    for name, w in (("δC", w_C), ("δe3*", w_e3), ("δe1*", w_e1)):
        if w < 0.0:
            return f"the weight of {name} is negative ({w:g} %)"
    total = w_C + w_e3 + w_e1
    if abs(total - 100.0) > WEIGHT_TOLERANCE:
        return f"the error weights add up to {total:.1f} %, not 100 %"
    return None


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
        for key in TIPS:
            getattr(self, key).setToolTip(TIPS[key])
        self.weights_message = QLabel("")
        self.weights_message.setObjectName("weightsMessage")
        self.weights_message.setWordWrap(True)
        # room for two lines from the start: a message that appeared later wrapped
        # into a row one line high and its second line was cut in half
        self._two_lines = 2 * self.weights_message.fontMetrics().lineSpacing() + 2
        self.weights_message.setMinimumHeight(self._two_lines)
        self.normalise = QPushButton("Make them add up to 100 %")
        self.normalise.setToolTip("scale the three weights in proportion so that they add "
                                  "up to 100 %")
        self.normalise.clicked.connect(self.normalise_weights)
        for box in (self.w_C, self.w_e3, self.w_e1):
            box.valueChanged.connect(self._check_weights)

        material = QGroupBox("Material")
        f = QFormLayout(material)
        f.addRow("Young's modulus E", self.E)
        f.addRow("Poisson's ratio ν", self.nu)
        f.addRow("Thickness rule", self.rule)
        f.addRow("Ls / t ratio", self.ratio)
        f.addRow("Thickness t", self.thickness)
        layout_box = QGroupBox("Discretization")
        f = QFormLayout(layout_box)
        f.addRow("Ribbons n", self.n)
        f.addRow("Central fraction a (of Ls)", self.a)
        f.addRow("Elements per ribbon", self.elements)
        weights = QGroupBox("Error weights of δ̄")
        f = QFormLayout(weights)
        f.addRow("δC", self.w_C)
        f.addRow("δe3*", self.w_e3)
        f.addRow("δe1*", self.w_e1)
        f.addRow(self.weights_message)
        f.addRow(self.normalise)

        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        self.ok_button = buttons.button(QDialogButtonBox.StandardButton.Ok)
        run_on = QGroupBox("Optimisation (this studio's, not the design's)")
        f = QFormLayout(run_on)
        self.scheduler = QLineEdit(self._remembered_scheduler())
        self.scheduler.setObjectName("settings.scheduler")
        self.scheduler.setPlaceholderText("this machine (or tcp://HOST:8786)")
        self.scheduler.setClearButtonEnabled(True)
        self.scheduler.setToolTip(SCHEDULER_TIP)
        self.scheduler_message = QLabel("")
        self.scheduler_message.setWordWrap(True)
        self.scheduler.textChanged.connect(lambda _: self.scheduler_message.setText(""))
        f.addRow("Run on", self.scheduler)
        f.addRow(self.scheduler_message)

        layout = QVBoxLayout(self)
        for w in (material, layout_box, weights, run_on, buttons):
            layout.addWidget(w)
        self._rule_changed()
        self._check_weights()

    def _check_weights(self) -> None:
        problem = weights_problem(self.w_C.value(), self.w_e3.value(), self.w_e1.value())
        self.ok_button.setEnabled(problem is None)
        self.normalise.setEnabled(problem is not None
                                  and self.w_C.value() + self.w_e3.value() + self.w_e1.value() > 0)
        if problem is not None:
            self._say(f"<span style='color:#b00000'>{problem}</span>")
        elif not self.weights_message.text().startswith("scaled"):
            self._say("")

    def _say(self, text: str) -> None:
        """Show ``text`` under the weights, tall enough for all its wrapped lines."""
        label = self.weights_message
        label.setText(text)
        need = label.heightForWidth(max(1, label.contentsRect().width()))
        label.setMinimumHeight(max(self._two_lines, need + 2))

    def normalise_weights(self) -> None:
        """Scale the weights to add up to 100 %, and say from what."""
        boxes = (self.w_C, self.w_e3, self.w_e1)
        values = [b.value() for b in boxes]
        total = sum(values)
        if total <= 0.0:
            return
        scaled = [round(100.0 * v / total, 1) for v in values]
        scaled[0] = round(100.0 - scaled[1] - scaled[2], 1)  # the rounding goes to δC
        for box, v in zip(boxes, scaled, strict=True):
            box.blockSignals(True)
            box.setValue(v)
            box.blockSignals(False)
        self._say(
            "scaled from " + " / ".join(f"{v:g}" for v in values)
            + " % to " + " / ".join(f"{v:g}" for v in scaled) + " %"
        )
        self._check_weights()

    def accept(self) -> None:
        # Enter in a spin box presses OK even while it is disabled: refuse here too
        if weights_problem(self.w_C.value(), self.w_e3.value(), self.w_e1.value()) is None:
            if self._store_scheduler():
                super().accept()

    def _studio_settings(self):
        """The main window's QSettings, when the dialog is opened from one."""
        from PySide6.QtCore import QSettings

        settings = getattr(self.parent(), "settings", None)
        return settings if isinstance(settings, QSettings) else None

    def _remembered_scheduler(self) -> str:
        settings = self._studio_settings()
        return str(settings.value(SCHEDULER_KEY, "") or "") if settings is not None else ""

    def _store_scheduler(self) -> bool:
        """Keep "Run on" in the studio's settings and give it to an idle
        Optimize panel; False (and why, in the dialog) for a mistyped address."""
        from studio.optimize.cluster import check_address

        text = self.scheduler.text().strip()
        try:
            address = check_address(text) if text else ""
        except ValueError as exc:
            self.scheduler_message.setText(f"<span style='color:#b00000'>{exc}</span>")
            return False
        settings = self._studio_settings()
        if settings is not None:
            settings.setValue(SCHEDULER_KEY, address)
        panel = getattr(self.parent(), "optimize_panel", None)
        if panel is not None and hasattr(panel, "scheduler") and not panel.running:
            panel.scheduler.setText(address)
        return True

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
