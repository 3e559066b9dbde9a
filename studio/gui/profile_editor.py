"""Draw mode: a 2D editor for the generatrix of a surface of revolution.

The designer works in the (ρ, x) half plane, ρ = distance from the X axis to
the right, height x up, both in mm. Double-click adds a control point, drag
moves it, right-click or Delete removes it (at least three stay). Points are
kept ordered by ρ, so the generatrix is a graph x(ρ) from the axis to the rim,
which is what a buckled ribbon surface over the platform needs.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import (
    QGraphicsEllipseItem,
    QGraphicsItem,
    QGraphicsPathItem,
    QGraphicsScene,
    QGraphicsView,
    QWidget,
)

POINT_PX = 11
MIN_POINTS = 3


class _ControlPoint(QGraphicsEllipseItem):
    def __init__(self, editor: ProfileEditor) -> None:
        r = POINT_PX / 2
        super().__init__(-r, -r, 2 * r, 2 * r)
        self._editor = editor
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsMovable)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsSelectable)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemSendsGeometryChanges)
        self.setBrush(QBrush(QColor("#2060c0")))
        self.setPen(QPen(Qt.GlobalColor.black, 1))
        self.setZValue(5)

    @property
    def rho_x(self) -> tuple[float, float]:
        return float(self.pos().x()), -float(self.pos().y())

    def itemChange(self, change, value):
        if change == QGraphicsItem.GraphicsItemChange.ItemPositionChange:
            # ρ >= 0 and x >= 0: the generatrix stays in the upper half plane
            value = QPointF(max(0.0, value.x()), min(0.0, value.y()))
        elif change == QGraphicsItem.GraphicsItemChange.ItemPositionHasChanged:
            self._editor._redraw_curve()
        return super().itemChange(change, value)

    def mouseReleaseEvent(self, event) -> None:
        super().mouseReleaseEvent(event)
        self._editor._emit_changed()


class ProfileEditor(QGraphicsView):
    """Control points of a generatrix x(ρ), editable with the mouse."""

    profileChanged = Signal(object)  # (K, 2) array of (ρ, x) mm, ordered by ρ

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setScene(QGraphicsScene(self))
        self.setRenderHint(QPainter.RenderHint.Antialiasing)
        self.setMinimumSize(200, 120)  # fits the Surface dock at 1280 x 720
        self._points: list[_ControlPoint] = []
        self._curve = QGraphicsPathItem()
        self._curve.setPen(QPen(QColor("#202020"), 0))
        self.scene().addItem(self._curve)
        self._axes = self.scene().addPath(QPainterPath(), QPen(QColor("#a0a0a0"), 0))
        # the core's generatrix through the points (a spline), drawn under them
        self._preview = self.scene().addPath(QPainterPath(), QPen(QColor("#d04020"), 0))
        self._preview.setZValue(1)
        self.set_profile(np.array([[0.0, 25.0], [12.5, 21.65], [21.65, 12.5], [25.0, 0.0]]))

    # -- public --------------------------------------------------------------
    def profile(self) -> np.ndarray:
        """The control points (ρ, x), ordered by ρ."""
        pts = np.array([p.rho_x for p in self._points], dtype=float).reshape(-1, 2)
        return pts[np.argsort(pts[:, 0], kind="stable")]

    def set_profile(self, points: np.ndarray) -> None:
        for p in self._points:
            self.scene().removeItem(p)
        self._points = []
        for rho, x in np.asarray(points, dtype=float):
            self._add(rho, x)
        self._redraw_curve()
        self._fit()

    def add_point(self, rho: float, x: float) -> None:
        self._add(rho, x)
        self._redraw_curve()
        self._emit_changed()

    def remove_point(self, item: QGraphicsItem) -> bool:
        if item not in self._points or len(self._points) <= MIN_POINTS:
            return False
        self._points.remove(item)
        self.scene().removeItem(item)
        self._redraw_curve()
        self._emit_changed()
        return True

    def set_preview(self, points: np.ndarray | None) -> None:
        """Show the surface's generatrix x(ρ) (K, 2) as computed by the core."""
        path = QPainterPath()
        if points is not None and len(points) > 1:
            path.moveTo(QPointF(points[0, 0], -points[0, 1]))
            for rho, x in points[1:]:
                path.lineTo(QPointF(rho, -x))
        self._preview.setPath(path)

    def point_view_pos(self, index: int):
        """Viewport position of the index-th point in ρ order (tests)."""
        order = np.argsort([p.rho_x[0] for p in self._points], kind="stable")
        return self.mapFromScene(self._points[int(order[index])].pos())

    # -- mouse and keys ------------------------------------------------------
    def mouseDoubleClickEvent(self, event) -> None:
        pos = self.mapToScene(event.position().toPoint())
        if not isinstance(self.itemAt(event.position().toPoint()), _ControlPoint):
            self.add_point(max(0.0, pos.x()), max(0.0, -pos.y()))
            return
        super().mouseDoubleClickEvent(event)

    def mousePressEvent(self, event) -> None:
        item = self.itemAt(event.position().toPoint())
        if event.button() == Qt.MouseButton.RightButton and isinstance(item, _ControlPoint):
            self.remove_point(item)
            return
        super().mousePressEvent(event)

    def keyPressEvent(self, event) -> None:
        if event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            removed = False
            for item in list(self.scene().selectedItems()):
                removed |= self.remove_point(item)
            if removed:
                return
        super().keyPressEvent(event)

    # -- internals -----------------------------------------------------------
    def _add(self, rho: float, x: float) -> None:
        p = _ControlPoint(self)
        p.setPos(QPointF(float(rho), -float(x)))
        self.scene().addItem(p)
        self._points.append(p)

    def _redraw_curve(self) -> None:
        pts = self.profile()
        path = QPainterPath()
        if len(pts):
            path.moveTo(QPointF(pts[0, 0], -pts[0, 1]))
            for rho, x in pts[1:]:
                path.lineTo(QPointF(rho, -x))
        self._curve.setPath(path)

    def _emit_changed(self) -> None:
        self.profileChanged.emit(self.profile())

    def _fit(self) -> None:
        pts = self.profile()
        if not len(pts):
            return
        size = max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])), 1.0) * 1.3
        axes = QPainterPath()
        axes.moveTo(0, 0)
        axes.lineTo(size, 0)
        axes.moveTo(0, 0)
        axes.lineTo(0, -size)
        self._axes.setPath(axes)
        rect = QRectF(-0.1 * size, -size, 1.2 * size, 1.15 * size)
        self.setSceneRect(rect)
        self.fitInView(rect, Qt.AspectRatioMode.KeepAspectRatio)

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        rect = self.sceneRect()
        if not rect.isEmpty():
            self.fitInView(rect, Qt.AspectRatioMode.KeepAspectRatio)
