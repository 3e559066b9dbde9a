"""Numeric entry of the movable sample points, in mm: A (or A1, A2, ...) of
the central strategy, the selected handle of a caged framework (its 64
handles would not fit the dock).

A drag is quick but imprecise; here the designer types y and z. Each typed
value becomes the same undoable move as a drag (the main window pushes it),
and the boxes follow the document, so undo and redo show here too.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import QDoubleSpinBox, QGridLayout, QLabel, QWidget

COORD_LIMIT_MM = 1e4  # wider than any preset; the domain D clamps the real range


class PointEditor(QWidget):
    """y, z spin boxes (mm) for each movable sample point of ribbon 0."""

    pointEdited = Signal(int, float, float)  # index in sample_points, y, z (mm)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.grid = QGridLayout(self)
        self.grid.setContentsMargins(0, 0, 0, 0)
        self.rows: dict[int, tuple[QLabel, QDoubleSpinBox, QDoubleSpinBox]] = {}
        self._syncing = False

    def set_points(self, points: np.ndarray, names: list[str], movable: list[bool],
                   selected: int = -1) -> None:
        """Show the document's movable points: the central strategy's A's (B
        mirrors A, so only A is offered), or else the selected handle alone
        (a caged handle "R3.B1"; its symmetry partners follow it)."""
        central = [i for i, (n, m) in enumerate(zip(names, movable, strict=True))
                   if m and n.startswith("A")]
        if central or any("." not in n for n, m in zip(names, movable, strict=True) if m):
            shown = central
        else:
            shown = [selected] if 0 <= selected < len(names) and movable[selected] else []
        if sorted(self.rows) != shown or any(self.rows[i][0].text() != f"{names[i]}:"
                                             for i in shown):
            self._rebuild(shown, names)
        self._syncing = True
        try:
            for i in shown:
                _, ybox, zbox = self.rows[i]
                for box, value in ((ybox, points[i][0]), (zbox, points[i][1])):
                    if abs(box.value() - float(value)) > 0.5 * 10 ** -box.decimals():
                        box.setValue(float(value))
        finally:
            self._syncing = False

    def _rebuild(self, shown: list[int], names: list[str]) -> None:
        for label, ybox, zbox in self.rows.values():
            for w in (label, ybox, zbox):
                self.grid.removeWidget(w)
                w.deleteLater()
        self.rows = {}
        for row, i in enumerate(shown):
            label = QLabel(f"{names[i]}:")
            tip = (f"sample point {names[i]} of ribbon 0 (B is its mirror through O)"
                   if names[i].startswith("A") else
                   f"sample point {names[i]} (its symmetry partners move with it; an end "
                   "A or D lands on the boundary of D along its ray from O)")
            label.setToolTip(f"{tip}; type a value and press Enter — one undo step")
            boxes = []
            for axis in ("y", "z"):
                box = QDoubleSpinBox()
                box.setObjectName(f"point.{names[i]}.{axis}")
                box.setRange(-COORD_LIMIT_MM, COORD_LIMIT_MM)
                box.setDecimals(2)
                box.setSingleStep(0.5)
                box.setPrefix(f"{axis} ")
                box.setSuffix(" mm")
                box.setKeyboardTracking(False)  # one edit per Enter, not per key
                box.setToolTip(f"{axis} of {names[i]} in the YZ platform plane, mm; a point "
                               "outside D is refused")
                box.valueChanged.connect(lambda _v, i=i: self._edited(i))
                boxes.append(box)
            self.grid.addWidget(label, row, 0)
            self.grid.addWidget(boxes[0], row, 1)
            self.grid.addWidget(boxes[1], row, 2)
            self.rows[i] = (label, boxes[0], boxes[1])

    def _edited(self, index: int) -> None:
        if self._syncing:
            return
        _, ybox, zbox = self.rows[index]
        self.pointEdited.emit(index, ybox.value(), zbox.value())
