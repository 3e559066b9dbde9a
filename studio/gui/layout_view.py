"""The 2D layout view: the YZ projection, y to the right, z up, in mm.

It shows the domain boundary D-bar, each ribbon's projected centroid line,
its two cutting lines (caged frameworks) and the design's sample points as
draggable handles; a toggle shows the flat precursor outlines instead, with
their dimensions. Like the 3D view it takes plain arrays; a ``clamp``
callback (the surface domain's) keeps inner handles in D and a ``rim``
callback keeps end handles on its boundary, on their ray from the centre.

Scene coordinates are (y, -z): Qt's y axis points down, and flipping the data
rather than the view keeps text upright.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen, QPolygonF
from PySide6.QtWidgets import (
    QGraphicsEllipseItem,
    QGraphicsItem,
    QGraphicsPathItem,
    QGraphicsScene,
    QGraphicsSimpleTextItem,
    QGraphicsView,
    QWidget,
)

from studio import workspace

HANDLE_PX = 12  # handle diameter on screen, independent of zoom
#: above this many handles their names are tooltips only (a caged layout has 65)
LABELLED_HANDLES = 16

#: clamp(y, z) -> (y, z, moved): the nearest admissible point and whether it moved
Clamp = Callable[[float, float], tuple[float, float, bool]]
#: rim(y, z) -> (y, z): the boundary point of D on the ray from its centre through (y, z)
Rim = Callable[[float, float], tuple[float, float]]


def to_scene(y: float, z: float) -> QPointF:
    return QPointF(float(y), -float(z))


def polyline_path(points: np.ndarray, closed: bool = False) -> QPainterPath:
    """A polyline through (y, z) points (mm) in scene coordinates."""
    path = QPainterPath()
    pts = np.asarray(points, dtype=float)
    if len(pts) == 0:
        return path
    # one polygon from a list: a lineTo per point cost ~5 ms an update on a
    # framework's lines (a Python call and a QPointF conversion each)
    path.addPolygon(QPolygonF([QPointF(y, -z) for y, z in pts.tolist()]))
    if closed:
        path.closeSubpath()
    return path


class Handle(QGraphicsEllipseItem):
    """A sample point the designer drags; reports to its view."""

    def __init__(self, view: LayoutView, index: int, name: str, movable: bool,
                 kind: str = "inner", labelled: bool = True) -> None:
        r = HANDLE_PX / 2
        super().__init__(-r, -r, 2 * r, 2 * r)
        self._view = view
        self.index = index
        self.name = name
        self.movable = movable
        self.kind = kind  # "end": slides along the boundary of D
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemSendsGeometryChanges)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsMovable, movable)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsSelectable, movable)
        if not movable:
            colour = QColor("#808080")
        else:
            colour = QColor("#2060c0") if kind == "end" else QColor("#d04020")
        self.setBrush(QBrush(colour))
        self.setPen(QPen(Qt.GlobalColor.black, 1))
        self.setZValue(10)
        if not movable:
            tip = f"{name} (on the rim, fixed)" if kind == "end" else f"{name} (fixed)"
        elif kind == "end":
            tip = f"{name} (an end: slides along the boundary of D)"
        else:
            tip = name
        self.setToolTip(tip)
        if movable:
            self.setCursor(Qt.CursorShape.OpenHandCursor)
        self.label = QGraphicsSimpleTextItem(name, self)
        self.label.setPos(r + 2, -2 * r)
        self.label.setVisible(labelled)

    @property
    def yz(self) -> tuple[float, float]:
        p = self.pos()
        return float(p.x()), -float(p.y())

    def itemChange(self, change, value):
        if change == QGraphicsItem.GraphicsItemChange.ItemPositionChange and self._view.clamp:
            if not self._view.syncing:
                if self.kind == "end" and self._view.rim is not None:
                    value = to_scene(*self._view.rim(value.x(), -value.y()))
                else:
                    y, z, moved = self._view.clamp(value.x(), -value.y())
                    if moved:
                        self._view.clamped.emit(self.name)
                    value = to_scene(y, z)
        elif change == QGraphicsItem.GraphicsItemChange.ItemPositionHasChanged:
            if not self._view.syncing:
                self._view.pointMoved.emit(self.index, *self.yz)
        return super().itemChange(change, value)

    def mousePressEvent(self, event) -> None:
        super().mousePressEvent(event)
        if self.movable:
            self._view.dragStarted.emit(self.index)

    def mouseReleaseEvent(self, event) -> None:
        super().mouseReleaseEvent(event)
        if self.movable:
            self._view.dragFinished.emit(self.index)


class LayoutView(QGraphicsView):
    """YZ projection with draggable sample points, or the flat precursor."""

    pointMoved = Signal(int, float, float)  # handle index, y, z (mm), while dragging
    dragStarted = Signal(int)
    dragFinished = Signal(int)
    clamped = Signal(str)  # a handle was held inside D

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setScene(QGraphicsScene(self))
        self.setRenderHint(QPainter.RenderHint.Antialiasing)
        self.setDragMode(QGraphicsView.DragMode.NoDrag)
        self.setMinimumSize(200, 150)  # fits the Layout dock at 1280 x 720
        self.clamp: Clamp | None = None
        self.rim: Rim | None = None
        self.syncing = False
        self.handles: list[Handle] = []
        self.partners: list[tuple[int, ...]] = []  # per handle: the handles moving with it
        self._boundary_item: QGraphicsPathItem | None = None
        self._line_items: list[QGraphicsPathItem] = []
        self._cut_items: list[QGraphicsPathItem] = []
        self._line_data: list[np.ndarray] = []  # what each line item draws
        self._cut_data: list[np.ndarray] = []
        self._precursor_items: list[QGraphicsItem] = []
        self._show_precursor = False
        self._boundary = np.zeros((0, 2))
        self._precursor: list[np.ndarray] = []
        self._thin: list[np.ndarray] = []
        self._cut_rings: tuple[list[np.ndarray], list[np.ndarray]] | None = None

    # -- content -------------------------------------------------------------
    def set_domain(self, boundary: np.ndarray, clamp: Clamp | None,
                   rim: Rim | None = None) -> None:
        """The domain boundary D-bar (closed polyline (M, 2)), its clamp and the
        rim snap of end handles (None: ends are clamped into D like the others)."""
        self._boundary = np.asarray(boundary, dtype=float)
        self.clamp = clamp
        self.rim = rim
        if self._boundary_item is not None:
            self.scene().removeItem(self._boundary_item)
        pen = QPen(QColor("#204080"), 0)  # cosmetic: 1 px at any zoom
        self._boundary_item = self.scene().addPath(
            polyline_path(self._boundary, closed=True), pen, QBrush(QColor(32, 64, 128, 20))
        )
        self._fit()

    def set_centroid_lines(self, lines: list[np.ndarray]) -> None:
        """Every ribbon's projected centroid line, (N, 2) of (y, z) each."""
        self._set_lines(self._line_items, self._line_data, lines, QPen(QColor("#303030"), 0))

    def set_cutting_lines(self, lines: list[np.ndarray]) -> None:
        """Every ribbon's two cutting lines, (N, 2) of (y, z) each (none for a
        strategy whose ribbons have no cutting lines of their own)."""
        pen = QPen(QColor("#3a8a3a"), 0)
        pen.setStyle(Qt.PenStyle.DashLine)
        self._set_lines(self._cut_items, self._cut_data, lines, pen)

    def _set_lines(self, items: list[QGraphicsPathItem], drawn: list[np.ndarray],
                   lines: list[np.ndarray], pen: QPen) -> None:
        """Make ``items`` (in place) draw ``lines``; ``drawn`` holds what each
        item draws. A live update moves lines and rarely adds one, so existing
        items get new paths where their line changed and items are added or
        removed only for a change in the number of lines: a removed and
        re-added item invalidates the scene's index and repaints its old and
        new rectangles, an unchanged line repaints nothing."""
        lines = [np.array(p, dtype=float) for p in lines]
        scene = self.scene()
        for item in items[len(lines):]:
            scene.removeItem(item)
        del items[len(lines):]
        del drawn[len(lines):]
        for k, (item, line) in enumerate(zip(items, lines, strict=False)):
            if drawn[k].shape != line.shape or not np.array_equal(drawn[k], line):
                item.setPath(polyline_path(line))
                drawn[k] = line
        for line in lines[len(items):]:
            item = scene.addPath(polyline_path(line), pen)
            item.setVisible(not self._show_precursor)
            items.append(item)
            drawn.append(line)

    def set_points(self, points: np.ndarray, names: list[str], movable: list[bool],
                   kinds: list[str] | None = None,
                   partners: list[tuple[int, ...]] | None = None) -> None:
        """Place the sample-point handles (recreated only if their number changed).

        ``kinds`` "end" (slides along the boundary of D) or "inner" per handle;
        ``partners`` per handle the indices that move with it by symmetry.
        """
        points = np.asarray(points, dtype=float)
        kinds = list(kinds) if kinds is not None else ["inner"] * len(points)
        self.partners = list(partners) if partners is not None else [()] * len(points)
        if (len(self.handles) != len(points) or [h.name for h in self.handles] != list(names)
                or [h.kind for h in self.handles] != kinds):
            for h in self.handles:
                self.scene().removeItem(h)
            labelled = len(points) <= LABELLED_HANDLES
            self.handles = [
                Handle(self, i, names[i], bool(movable[i]), kinds[i], labelled)
                for i in range(len(points))
            ]
            for h in self.handles:
                self.scene().addItem(h)
                h.setVisible(not self._show_precursor)
        self.syncing = True
        try:
            for h, (y, z) in zip(self.handles, points, strict=True):
                if h.yz != (float(y), float(z)):
                    h.setPos(to_scene(y, z))
        finally:
            self.syncing = False

    def set_precursor(self, outlines: list[np.ndarray],
                      thin: list[np.ndarray] | None = None) -> None:
        """Flat precursor outlines (closed polylines (M, 2) in mm), one per ribbon
        at its cut width w'; ``thin`` the sandwich's thin layer at the full width
        of eq. 8, one per ribbon (None or empty: no thin layer)."""
        self._precursor = [np.asarray(o, dtype=float) for o in outlines]
        self._thin = [np.asarray(o, dtype=float) for o in (thin or [])]
        self._cut_rings = None  # united when next drawn
        if self._show_precursor:
            self._draw_precursor()

    def precursor_cut(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The rings drawn for the precursor: the thick layer's cut and the thin
        layer's (empty without one), each ring (k, 2) mm, united at the joint
        as the DXF's CUT_THICK and CUT_THIN are."""
        if self._cut_rings is None:
            self._cut_rings = (workspace.precursor_cut(self._precursor),
                               workspace.precursor_cut(self._thin))
        return self._cut_rings

    def show_precursor(self, on: bool) -> None:
        """Toggle between the YZ layout and the flat precursor."""
        self._show_precursor = bool(on)
        for item in [*self._line_items, *self._cut_items, *self.handles]:
            item.setVisible(not on)
        if self._boundary_item is not None:
            self._boundary_item.setVisible(not on)
        if on:
            self._draw_precursor()
        else:
            self._clear_precursor()
        self._fit()

    @property
    def showing_precursor(self) -> bool:
        return self._show_precursor

    def set_selected(self, index: int) -> None:
        """Ring the selected sample point (the state's selection) and, thinner,
        its symmetry partners; a crowded layout names the selected one."""
        ok = index is not None and 0 <= index < len(self.partners)
        partners = set(self.partners[index]) if ok else set()
        labelled = len(self.handles) <= LABELLED_HANDLES
        for h in self.handles:
            width = 3 if h.index == index else 2 if h.index in partners else 1
            h.setPen(QPen(Qt.GlobalColor.black, width))
            h.label.setVisible(labelled or h.index == index)

    def handle_view_pos(self, index: int):
        """Where handle ``index`` is on the viewport (for tests and tooltips)."""
        return self.mapFromScene(self.handles[index].pos())

    # -- internals -----------------------------------------------------------
    def _clear_precursor(self) -> None:
        for item in self._precursor_items:
            self.scene().removeItem(item)
        self._precursor_items = []

    def _draw_precursor(self) -> None:
        self._clear_precursor()
        if not self._precursor:
            return
        thick, thin = self.precursor_cut()
        # the real outline: what the laser cuts, the ribbons united at the joint
        # (holes between arms stay holes: odd-even fill of all rings in one path)
        for rings, pen, brush, z in (
            (thin, QPen(QColor("#1878a0"), 0, Qt.PenStyle.DashLine),
             QBrush(QColor(60, 170, 210, 45)), -1),
            (thick, QPen(QColor("#a03000"), 0), QBrush(QColor(220, 120, 40, 90)), 0),
        ):
            if not rings:
                continue
            path = QPainterPath()
            path.setFillRule(Qt.FillRule.OddEvenFill)
            for ring in rings:
                path.addPath(polyline_path(ring, closed=True))
            item = self.scene().addPath(path, pen, brush)
            item.setZValue(z)
            self._precursor_items.append(item)
        if thin:
            note = QGraphicsSimpleTextItem("dashed: thin layer (full width, eq. 8)")
            note.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            pts = np.vstack(thin)
            note.setPos(to_scene(pts[:, 0].min(), pts[:, 1].max()))
            self.scene().addItem(note)
            self._precursor_items.append(note)
        allpts = np.vstack(self._precursor + self._thin)
        (ymin, zmin), (ymax, zmax) = allpts.min(axis=0), allpts.max(axis=0)
        self._precursor_items += self._dimension(ymin, ymax, zmin, horizontal=True)
        self._precursor_items += self._dimension(zmin, zmax, ymax, horizontal=False)

    def _dimension(self, a: float, b: float, at: float, horizontal: bool) -> list[QGraphicsItem]:
        """A dimension line with its length in mm, just outside the outlines."""
        span = max(b - a, 1e-9)
        gap = 0.06 * span + 1.0
        pen = QPen(QColor("#000000"), 0)
        if horizontal:
            p, q = to_scene(a, at - gap), to_scene(b, at - gap)
        else:
            p, q = to_scene(at + gap, a), to_scene(at + gap, b)
        line = self.scene().addLine(p.x(), p.y(), q.x(), q.y(), pen)
        text = QGraphicsSimpleTextItem(f"{b - a:.1f} mm")
        text.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        text.setPos((p + q) / 2)
        self.scene().addItem(text)
        return [line, text]

    def _fit(self) -> None:
        rect = QRectF()
        if self._show_precursor and self._precursor:
            pts = np.vstack(self._precursor + self._thin)
            (y0, z0), (y1, z1) = pts.min(axis=0), pts.max(axis=0)
            pad = 0.15 * max(y1 - y0, z1 - z0)  # room for the dimension lines
            rect = QRectF(to_scene(y0, z1), to_scene(y1 + pad, z0 - pad))
        elif self._boundary_item is not None:
            rect = self._boundary_item.boundingRect()
        if rect.isEmpty():
            return
        m = 0.08 * max(rect.width(), rect.height())
        rect = QRectF(rect).adjusted(-m, -m, m, m)
        self.setSceneRect(rect)
        self.fitInView(rect, Qt.AspectRatioMode.KeepAspectRatio)

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._fit()
