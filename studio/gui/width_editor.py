"""The width-profile editor: handles along ribbon 0 in the layout view.

A width profile (studio.design.width.profile_width) is k control values of
w-bar in (0, 1] at evenly spaced positions u_j = j / (k - 1) of
|S - Ls/2| / (Ls/2), from the joint (j = 0) to the bonded end (j = k - 1),
the same on both halves of the ribbon. Each control is a handle on the
layout's YZ projection of ribbon 0, at the projected centroid point of its
arc length, offset along the line's normal by w-bar times a fixed height
(``SCALE`` of the domain's size): the offset *is* w-bar, 1 on the dashed
guide line, 0 on the ribbon. A handle slides only along its normal; its
mirror on the other half moves with it. The profile curve through the
handles is drawn with the same PCHIP the design uses.

The editor takes plain arrays like the rest of the layout view and reports
moves as signals; the window turns them into documents and undo steps.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, QPointF, QSize, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPen
from PySide6.QtWidgets import (
    QGraphicsEllipseItem,
    QGraphicsItem,
    QGraphicsPathItem,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from studio.gui.layout_view import LayoutView, polyline_path, to_scene

HANDLE_PX = 11
#: the offset of w-bar = 1 from the ribbon, as a fraction of the domain's half size
SCALE = 0.22
#: the smallest w-bar a handle can be dragged to, the closed form's own floor
#: (the design takes (0, 1]; the cut width never goes below min_width anyway)
WBAR_LOW = 0.01
#: samples of the drawn profile curve on each half
CURVE_SAMPLES = 41
COLOUR = QColor("#7a2aa8")


def pchip(values: np.ndarray, u: np.ndarray) -> np.ndarray:
    """w-bar at positions u in [0, 1] through the controls at j / (k - 1): the
    design's own interpolant (studio.design.width.profile_width)."""
    from studio.design.width import profile_width

    # profile_width takes |S - Ls/2| / (Ls/2): with Ls = 2, S = 1 + u
    return np.asarray(profile_width(1.0 + np.asarray(u, dtype=float), 2.0, values), dtype=float)


class WidthHandle(QGraphicsEllipseItem):
    """One control value: slides along the normal of the ribbon at its anchor."""

    def __init__(self, editor: WidthProfileEditor, control: int, half: int) -> None:
        r = HANDLE_PX / 2
        super().__init__(-r, -r, 2 * r, 2 * r)
        self._editor = editor
        self.control = control  # j: 0 at the joint .. k - 1 at the bonded end
        self.half = half  # -1: the L half (S < Ls/2), +1: the R half
        self.anchor = np.zeros(2)
        self.normal = np.array([0.0, 1.0])
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemSendsGeometryChanges)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsMovable)
        self.setBrush(QBrush(QColor("#ffffff")))
        self.setPen(QPen(COLOUR, 2))
        # under the sample points: where a width handle sits on one, the point wins
        self.setZValue(9.5)
        self.setCursor(Qt.CursorShape.SizeVerCursor)

    def value_at(self, y: float, z: float) -> float:
        """The w-bar a handle dragged to (y, z) mm stands for (clamped)."""
        h = self._editor.height
        t = float(np.dot(np.array([y, z]) - self.anchor, self.normal)) / h if h > 0 else 1.0
        return float(min(1.0, max(WBAR_LOW, t)))

    def place(self, value: float) -> None:
        y, z = self.anchor + value * self._editor.height * self.normal
        self.setPos(to_scene(y, z))

    def itemChange(self, change, value):
        ed = self._editor
        if change == QGraphicsItem.GraphicsItemChange.ItemPositionChange and not ed.syncing:
            # only along the normal: the offset is w-bar, the arc length is fixed
            w = self.value_at(value.x(), -value.y())
            y, z = self.anchor + w * ed.height * self.normal
            value = QPointF(float(y), -float(z))
        elif change == QGraphicsItem.GraphicsItemChange.ItemPositionHasChanged \
                and not ed.syncing:
            p = self.pos()
            ed._handle_moved(self, self.value_at(p.x(), -p.y()))
        return super().itemChange(change, value)

    def mousePressEvent(self, event) -> None:
        super().mousePressEvent(event)
        self._editor.dragStarted.emit(self.control)

    def mouseReleaseEvent(self, event) -> None:
        super().mouseReleaseEvent(event)
        self._editor.dragFinished.emit(self.control)


class WidthProfileEditor(QObject):
    """The width handles of ribbon 0 in a :class:`LayoutView`'s scene.

    ``set_ribbon`` gives the projected centroid line (nodes at evenly spaced
    arc length, as the design samples it) and the domain's size; ``set_profile``
    the control values (None: uniform, every w-bar 1). While a handle is
    dragged, ``profileMoved(j, w)`` reports control j's new value.
    """

    profileMoved = Signal(int, float)
    dragStarted = Signal(int)
    dragFinished = Signal(int)

    def __init__(self, view: LayoutView) -> None:
        super().__init__(view)
        self.view = view
        self.syncing = False
        self.height = 1.0  # mm: the offset of w-bar = 1
        self.handles: list[WidthHandle] = []
        self.values = np.ones(0)
        self._line = np.zeros((0, 2))
        self._enabled = False
        self._curve: QGraphicsPathItem | None = None
        self._guide: QGraphicsPathItem | None = None

    # -- content -------------------------------------------------------------
    def set_ribbon(self, line: np.ndarray | None, domain_size: float) -> None:
        """Ribbon 0's projected centroid line (N + 1, 2) mm at its nodes (None:
        no ribbon to edit) and the domain's half size (mm, sets the scale)."""
        new = np.zeros((0, 2)) if line is None else np.array(line, dtype=float)
        height = max(SCALE * float(domain_size), 1e-6)
        # every live result and every mouse move of a drag pass here: redraw
        # only what changed (the handles and curves cost ~18 ms an update)
        if height == self.height and new.shape == self._line.shape \
                and np.array_equal(new, self._line):
            return
        self._line = new
        self.height = height
        self._redraw()

    def set_profile(self, values, k: int) -> None:
        """The control values (None: uniform, k handles at w-bar = 1)."""
        vals = np.ones(int(k)) if values is None else np.array(values, dtype=float)
        if len(vals) == len(self.values) and np.array_equal(vals, self.values):
            return
        if len(vals) != len(self.values):
            self._make_handles(len(vals))
        self.values = vals
        self._redraw()

    def set_enabled(self, on: bool) -> None:
        """Shown only for a design that takes a width profile (the central strategy)."""
        if bool(on) == self._enabled:
            return
        self._enabled = bool(on)
        self._redraw()

    def refresh(self) -> None:
        """Show or hide the handles as the view shows the layout or the precursor."""
        self._redraw()

    @property
    def shown(self) -> bool:
        return bool(self._enabled and self.handles and self.handles[0].isVisible())

    def handle_view_pos(self, control: int, half: int = -1):
        """Where control ``control``'s handle on ``half`` is on the viewport (tests)."""
        for h in self.handles:
            if h.control == control and (h.half == half or control == 0):
                return self.view.mapFromScene(h.pos())
        raise IndexError(control)

    def handle_of(self, control: int, half: int = -1) -> WidthHandle:
        for h in self.handles:
            if h.control == control and (h.half == half or control == 0):
                return h
        raise IndexError(control)

    # -- internals -----------------------------------------------------------
    def _make_handles(self, k: int) -> None:
        scene = self.view.scene()
        for h in self.handles:
            scene.removeItem(h)
        # the joint's control is one handle; every other control has one per half
        self.handles = [WidthHandle(self, 0, -1)]
        for j in range(1, k):
            self.handles += [WidthHandle(self, j, -1), WidthHandle(self, j, +1)]
        for h in self.handles:
            scene.addItem(h)

    def _frame(self, u: np.ndarray, half: int) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit normals of the projected line at positions u of one
        half (the normal turned +90 deg from the L-to-R direction, so both
        halves' handles stand on the same side)."""
        line = self._line
        n = len(line) - 1
        x = (0.5 + 0.5 * half * np.asarray(u, dtype=float)) * n  # node index, fractional
        idx = np.arange(n + 1)
        pts = np.column_stack([np.interp(x, idx, line[:, 0]), np.interp(x, idx, line[:, 1])])
        tan = np.gradient(line, axis=0)
        t = np.column_stack([np.interp(x, idx, tan[:, 0]), np.interp(x, idx, tan[:, 1])])
        t /= np.maximum(np.linalg.norm(t, axis=1), 1e-12)[:, None]
        return pts, np.column_stack([-t[:, 1], t[:, 0]])

    def _redraw(self) -> None:
        ok = self._enabled and len(self._line) >= 3 and len(self.values) >= 2 \
            and not self.view.showing_precursor
        for h in self.handles:
            h.setVisible(ok)
        for item in (self._curve, self._guide):
            if item is not None:
                item.setVisible(ok)
        if not ok:
            return
        k = len(self.values)
        u = np.linspace(0.0, 1.0, k)
        frames = {half: self._frame(u, half) for half in (-1, +1)}  # one per half, not per handle
        self.syncing = True
        try:
            for h in self.handles:
                p, nrm = frames[h.half]
                h.anchor, h.normal = p[h.control], nrm[h.control]
                h.place(float(self.values[h.control]))
                tip = self._tip(h.control)
                if tip != h.toolTip():
                    h.setToolTip(tip)
        finally:
            self.syncing = False
        self._draw_curves()

    def _tip(self, j: int) -> str:
        k = len(self.values)
        where = "the joint" if j == 0 else "the bonded end" if j == k - 1 else \
            f"{j}/{k - 1} of the way from the joint to the end"
        return (f"width control {j}: w̄ = {self.values[j]:.3f} at {where} (both halves); "
                "drag up or down: the offset from the ribbon is w̄, 1 on the dashed line")

    def _draw_curves(self) -> None:
        us = np.linspace(0.0, 1.0, CURVE_SAMPLES)
        w = pchip(self.values, us)
        curve, guide = [], []
        for half in (-1, +1):
            p, nrm = self._frame(us, half)
            order = slice(None, None, -1) if half < 0 else slice(None)
            curve.append((p + (w * self.height)[:, None] * nrm)[order])
            guide.append((p + self.height * nrm)[order])
        scene = self.view.scene()
        path_c = polyline_path(np.vstack(curve))
        path_g = polyline_path(np.vstack(guide))
        if self._curve is None:
            self._curve = scene.addPath(path_c, QPen(COLOUR, 0))
            pen = QPen(COLOUR, 0, Qt.PenStyle.DashLine)
            self._guide = scene.addPath(path_g, pen)
            self._curve.setZValue(9)
            self._guide.setZValue(9)
        else:
            self._curve.setPath(path_c)
            self._guide.setPath(path_g)

    def _handle_moved(self, handle: WidthHandle, value: float) -> None:
        self.values = self.values.copy()
        self.values[handle.control] = value
        self.syncing = True
        try:
            for h in self.handles:  # the mirror on the other half moves with it
                if h is not handle and h.control == handle.control:
                    h.place(value)
        finally:
            self.syncing = False
        handle.setToolTip(self._tip(handle.control))
        self._draw_curves()
        self.profileMoved.emit(handle.control, value)


class WidthProfileBar(QWidget):
    """The editor's controls under the layout: k, the closed form, uniform."""

    kChanged = Signal(int)
    momentRequested = Signal()
    uniformRequested = Signal()

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        outer = QVBoxLayout(self)
        outer.setContentsMargins(0, 0, 0, 0)
        row = QHBoxLayout()
        row.setContentsMargins(0, 0, 0, 0)
        outer.addLayout(row)
        name = QLabel("width profile k")
        tip = ("number of width controls from the joint to the bonded end (the same on "
               "both halves); changing it resamples the profile")
        name.setToolTip(tip)
        row.addWidget(name)
        self.k_spin = QSpinBox(objectName="width.k")
        self.k_spin.setRange(2, 16)
        self.k_spin.setValue(5)
        self.k_spin.setToolTip(tip)
        self.k_spin.valueChanged.connect(self.kChanged)
        row.addWidget(self.k_spin)
        self.moment_button = QPushButton("Moment profile", objectName="width.moment")
        self.moment_button.setToolTip("the closed-form width profile of the moment balance "
                                      "EI κ = M0 − P X for this meridian (one undo step)")
        self.moment_button.clicked.connect(self.momentRequested)
        # the buttons on a row of their own: the left docks stay as narrow as before
        row.addStretch(1)
        row = QHBoxLayout()
        row.setContentsMargins(0, 0, 0, 0)
        outer.addLayout(row)
        row.addWidget(self.moment_button)
        self.uniform_button = QPushButton("Uniform", objectName="width.uniform")
        self.uniform_button.setToolTip("remove the width profile: eq. 8's full width "
                                       "(w̄ = 1) everywhere")
        self.uniform_button.clicked.connect(self.uniformRequested)
        row.addWidget(self.uniform_button)
        row.addStretch(1)
        # one line each, elided to the dock's width with the whole text as tooltip: a
        # wrapped label in the dock was squeezed below its height and overdrawn
        self.info = ElidedLabel("the document's width profile: w̄ from the joint to the end",
                                objectName="width.info")
        outer.addWidget(self.info)
        self.cut = ElidedLabel("of the design drawn: the narrowest width the laser cuts and "
                               "each bonded end's width, against the narrowest a wedge's "
                               "bonding face holds", objectName="width.cut")
        outer.addWidget(self.cut)

    def show_profile(self, values, min_width: float | None) -> None:
        """The profile in words (None: uniform)."""
        if values is None:
            self.info.set_full_text("uniform width (eq. 8): drag a purple handle to profile it")
        else:
            text = " ".join(f"{v:.2f}" for v in values)
            floor = "" if min_width is None else f"; cut ≥ {min_width:g} mm"
            self.info.set_full_text(f"w̄ joint → end: {text}{floor}")

    def show_cut(self, narrowest: float | None, ends: list[float], wedge_min: float) -> None:
        """The drawn design's narrowest cut width and bonded-end widths (mm)."""
        if narrowest is None:
            self.cut.set_full_text("")
            return
        short = [w for w in ends if w < wedge_min]
        verdict = (f"{len(short)} end(s) narrower than a wedge's {wedge_min:g} mm"
                   if short else f"wide enough for wedges (≥ {wedge_min:g} mm)")
        end_text = ", ".join(f"{w:.2f}" for w in sorted(set(round(w, 6) for w in ends)))
        self.cut.set_full_text(f"narrowest cut {narrowest:.2f} mm; ends {end_text} mm: "
                               f"{verdict}")
        style = "color: #b00000" if short else ""
        if style != self.cut.styleSheet():
            # a style sheet set, even the same one, re-polishes the label and
            # relays out the window around it: at every live update a full
            # repaint of the main window (~17 ms of GL compositing)
            self.cut.setStyleSheet(style)


class ElidedLabel(QWidget):
    """A one-line label that elides its text to its width; the whole text is its
    tooltip (and ``full_text``), its role the tooltip while it is empty.

    The text is a QLabel placed by hand inside this widget, which has no
    layout: a QLabel's new text asks its parent's layout for a new geometry,
    and in a layout these labels, new at every live update, relaid out and
    repainted the whole main window each time (~17 ms of GL compositing).
    One line is always as tall, so nothing around needs to know.
    """

    def __init__(self, role: str, objectName: str = "") -> None:
        super().__init__(objectName=objectName)
        self._role = role
        self.full_text = ""
        self._label = QLabel("", self)
        self.setToolTip(role)
        # any width: the dock, not this text, decides how wide the column is
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.setMinimumWidth(1)

    def sizeHint(self) -> QSize:
        return QSize(1, self._label.sizeHint().height())

    def minimumSizeHint(self) -> QSize:
        return self.sizeHint()

    def text(self) -> str:
        """The text shown (elided to the width)."""
        return self._label.text()

    def set_full_text(self, text: str) -> None:
        if text == self.full_text:  # every mouse move of a drag passes here
            return
        self.full_text = text
        self.setToolTip(f"{text}\n({self._role})" if text else self._role)
        self._elide()

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._label.setGeometry(self.rect())
        self._elide()

    def _elide(self) -> None:
        shown = self._label.fontMetrics().elidedText(
            self.full_text, Qt.TextElideMode.ElideRight, max(1, self.width()))
        if shown != self._label.text():
            self._label.setText(shown)
