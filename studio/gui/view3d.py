"""The 3D view: target surface, target centroid lines, assembled ribbons (and the
sandwich's thin layer), wedges.

It takes plain arrays (no core objects), so it can be fed by the live solve,
the optimiser's best design or a loaded project alike. Every VTK object is
created and changed here, on the GUI thread. Redraws copy new coordinates into
the existing PolyData when the topology is unchanged, which is the common
case while a handle is dragged.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pyvista as pv
from PySide6.QtCore import QSize, Qt, Signal
from PySide6.QtGui import QGuiApplication, QShowEvent
from PySide6.QtWidgets import QVBoxLayout, QWidget

from studio.workspace.model import RibbonDraw, WedgeDraw

__all__ = ["RibbonDraw", "View3D", "WedgeDraw"]
from pyvistaqt import QtInteractor

#: resolution of the 3D render while a handle is dragged (of the pane's
#: pixels per side): in software GL a drag frame costs ~18 ms of Qt's
#: full-size blit, alpha clear and composite plus the scene per pixel; 0.45
#: instead of 0.6 halves the scene's pixels, ~34 -> ~30 ms CPU a frame
FAST_SCALE = 0.45
#: environment variable: "direct" keeps the 3D view an ordinary (alien) child
#: widget, for a platform whose native child windows misbehave
EMBED_ENV = "STUDIO_3D_EMBED"

CAMERAS = {
    # the platform is the YZ plane, X out of plane: "top" looks down -X
    "top": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "side": ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0)),
    "iso": ((1.0, -1.0, 0.8), (1.0, 0.0, 0.0)),
}


def wants_native_window() -> bool:
    """Whether the 3D view becomes a native child window (see :class:`View3D`).

    Not on the ``offscreen``/``minimal`` platforms (no windowing system to
    isolate from), nor when :data:`EMBED_ENV` says ``direct``.
    """
    if os.environ.get(EMBED_ENV, "").strip().lower() == "direct":
        return False
    app = QGuiApplication.instance()
    platform = app.platformName() if app is not None else ""
    return platform not in ("offscreen", "minimal")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross's axis handling costs more than the products on these sizes;
    # the same products and differences, so the same values
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _strip_normals(p: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """Unit e2 x tangent at the nodes of strips p, e2 (..., N, 3)."""
    nrm = _cross(e2, np.gradient(p, axis=-2))
    nrm /= np.maximum(np.linalg.norm(nrm, axis=-1), 1e-12)[..., None]
    return nrm


#: faces of stacked strips, per (ribbon count, node count): a live update
#: draws the same strips again and again
_FACES: dict = {}


def _stacked_faces(R: int, n: int) -> np.ndarray:
    key = (R, n)
    faces = _FACES.get(key)
    if faces is None:
        i = (2 * n * np.arange(R)[:, None] + 2 * np.arange(n - 1)[None, :]).ravel()
        faces = np.column_stack([np.full(len(i), 4), i, i + 1, i + 3, i + 2]).ravel()
        faces.flags.writeable = False
        if len(_FACES) > 16:
            _FACES.clear()
        _FACES[key] = faces
    return faces


def _stacked_strips(ribbons: list[RibbonDraw], widths=None, offset: float = 0.0):
    """strip_arrays for ribbons of one node count, all in one set of (R, N)
    array operations (the values of the per-ribbon loop); ``widths`` replaces
    the ribbons' widths and ``offset`` moves each strip that fraction of its
    length along its normal (the thin layer)."""
    p = np.stack([np.asarray(r.points, dtype=float) for r in ribbons])
    e2 = np.stack([np.asarray(r.e2, dtype=float) for r in ribbons])
    R, n = p.shape[:2]
    nrm = _strip_normals(p, e2)
    if offset:
        length = np.linalg.norm(np.diff(p, axis=1), axis=2).sum(axis=1)
        p = p + (offset * length)[:, None, None] * nrm
        nrm = _strip_normals(p, e2)
    w = np.stack([np.asarray(r.width if widths is None else widths[k], dtype=float)
                  for k, r in enumerate(ribbons)])
    half = (0.5 * w)[:, :, None] * e2
    side = np.empty((R, 2 * n, 3))
    side[:, 0::2] = p - half
    side[:, 1::2] = p + half
    u1 = np.repeat(np.stack([np.asarray(r.u1, dtype=float) for r in ribbons]), 2, axis=1)
    return (side.reshape(-1, 3), _stacked_faces(R, n), u1.ravel(),
            np.repeat(nrm, 2, axis=1).reshape(-1, 3))


def _uniform(ribbons: list[RibbonDraw]) -> bool:
    """Whether the ribbons can be stacked: one node count of at least 2."""
    if not ribbons:
        return False
    n = len(ribbons[0].points)
    return n >= 2 and all(len(r.points) == n and len(r.u1) == n for r in ribbons)


def strip_arrays(ribbons: list[RibbonDraw]):
    """The quad strips' points (2N, 3), faces (VTK cell array), U1 per point
    and point normals, all ribbons together; None when no ribbon has 2 nodes.
    Plain arrays: a live update copies them into the drawn mesh."""
    if _uniform(ribbons):
        return _stacked_strips(ribbons)
    return _strips_one_by_one(ribbons)


def _strips_one_by_one(ribbons: list[RibbonDraw]):
    """strip_arrays ribbon by ribbon (ribbons of different node counts)."""
    pts, faces, u1, normals = [], [], [], []
    offset = 0
    for r in ribbons:
        p = np.asarray(r.points, dtype=float)
        n = len(p)
        if n < 2:
            continue
        e2 = np.asarray(r.e2, dtype=float)
        half = (0.5 * np.asarray(r.width, dtype=float))[:, None] * e2
        side = np.empty((2 * n, 3))
        side[0::2] = p - half
        side[1::2] = p + half
        pts.append(side)
        u1.append(np.repeat(np.asarray(r.u1, dtype=float), 2))
        normals.append(np.repeat(_strip_normals(p, e2), 2, axis=0))
        i = offset + 2 * np.arange(n - 1)
        faces.append(np.column_stack([np.full(n - 1, 4), i, i + 1, i + 3, i + 2]))
        offset += 2 * n
    if not pts:
        return None
    return np.vstack(pts), np.vstack(faces).ravel(), np.concatenate(u1), np.vstack(normals)


def strip_mesh(ribbons: list[RibbonDraw]) -> pv.PolyData:
    """A quad strip per ribbon, its real width wide: points ± w/2·e2.

    The point normals (e2 × tangent, on both edges of the strip) are computed
    here, so the mesh is drawn smooth as it is: no normals filter copies it,
    and coordinates copied into it later are what the view shows.
    """
    arrays = strip_arrays(ribbons)
    if arrays is None:
        return pv.PolyData()
    points, faces, u1, normals = arrays
    mesh = pv.PolyData(points, faces)
    mesh.point_data["U1 (mm)"] = u1
    mesh.point_data["Normals"] = normals
    mesh.point_data.active_normals_name = "Normals"
    mesh.point_data.active_scalars_name = "U1 (mm)"
    return mesh


def _same_topology(mesh: pv.PolyData | None, points: np.ndarray, faces: np.ndarray,
                   drawn: np.ndarray | None = None) -> bool:
    """Whether ``mesh`` has these many points and exactly these faces
    (``drawn``: the faces it was built with, if kept; reading ``mesh.faces``
    converts VTK's cell array, ~1 ms a call in a drag's update)."""
    if mesh is None or mesh.n_points != len(points):
        return False
    if drawn is None:
        drawn = mesh.faces
    return drawn is faces or (drawn.shape == faces.shape and np.array_equal(drawn, faces))


#: the thin layer is drawn this fraction of the ribbon's length under the thick
#: one (along e1, the underside): apart enough for the depth buffer, close
#: enough to read as one sandwich
THIN_OFFSET = 0.004
THIN_COLOUR = "#7fc8e0"


def thin_layer_mesh(ribbons: list[RibbonDraw]) -> pv.PolyData:
    """The sandwich's thin layer (Sec. 2.5.1): a strip of the full width w(S) of
    eq. 8 along each assembled ribbon that has one (``width_full``), just under
    the thick strip, so the gaps the narrower thick ribbons leave show in it."""
    mesh = strip_mesh(thin_layer_ribbons(ribbons))
    if "U1 (mm)" in mesh.point_data:
        mesh.point_data.remove("U1 (mm)")  # one colour: U1 belongs to the thick ribbons
    return mesh


def thin_layer_arrays(ribbons: list[RibbonDraw]):
    """strip_arrays of the thin layer (``thin_layer_ribbons``), or None."""
    layered = [r for r in ribbons if r.width_full is not None]
    if _uniform(layered):
        return _stacked_strips(layered, [r.width_full for r in layered], THIN_OFFSET)
    return strip_arrays(thin_layer_ribbons(ribbons))


def thin_layer_ribbons(ribbons: list[RibbonDraw]) -> list[RibbonDraw]:
    """The thin layer's strips as ribbons: each ribbon that has one, moved
    :data:`THIN_OFFSET` of its length along its underside, at ``width_full``."""
    layers = []
    for r in ribbons:
        if r.width_full is None:
            continue
        p = np.asarray(r.points, dtype=float)
        if len(p) < 2:
            continue
        nrm = _strip_normals(p, np.asarray(r.e2, dtype=float))
        length = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        layers.append(dataclasses.replace(r, points=p + THIN_OFFSET * length * nrm,
                                          width=np.asarray(r.width_full, dtype=float)))
    return layers


def lines_arrays(lines: list[np.ndarray]):
    """Polylines (each (N, 3)) as points and a VTK line cell array; None if none."""
    lines = [np.asarray(p, dtype=float) for p in lines if len(p) >= 2]
    if not lines:
        return None
    cells, offset = [], 0
    for p in lines:
        cells.append(np.concatenate([[len(p)], offset + np.arange(len(p))]))
        offset += len(p)
    return np.vstack(lines), np.concatenate(cells)


def lines_mesh(lines: list[np.ndarray]) -> pv.PolyData:
    """Polylines (each (N, 3)) as one PolyData."""
    arrays = lines_arrays(lines)
    if arrays is None:
        return pv.PolyData()
    # lines only: PolyData(points) alone would add a vertex cell per point
    return pv.PolyData(arrays[0], lines=arrays[1])


#: corners of the unit box, x fastest; the six faces as quads of those corners
_BOX_CORNERS = np.array(
    [[sx, sy, sz] for sz in (-0.5, 0.5) for sy in (-0.5, 0.5) for sx in (-0.5, 0.5)]
)
_BOX_FACES = np.array(
    [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
)


def wedge_points(wedges: list[WedgeDraw]) -> np.ndarray:
    """The boxes' corners (8 per wedge, x fastest), mm."""
    if not wedges:
        return np.zeros((0, 3))
    return np.vstack([np.asarray(w.center, dtype=float)
                      + (_BOX_CORNERS * np.asarray(w.size, dtype=float))
                      @ np.asarray(w.axes, dtype=float) for w in wedges])


def wedges_mesh(wedges: list[WedgeDraw]) -> pv.PolyData:
    """Oriented boxes, one PolyData of 6 quads each (same topology for the same count)."""
    if not wedges:
        return pv.PolyData()
    faces = [np.column_stack([np.full(6, 4), 8 * k + _BOX_FACES]) for k in range(len(wedges))]
    return pv.PolyData(wedge_points(wedges), np.vstack(faces).ravel())


def surface_mesh(X: np.ndarray, Y: np.ndarray, Z: np.ndarray) -> pv.PolyData:
    """The target surface from its drawing grid; NaN points (outside D) dropped."""
    X, Y, Z = (np.asarray(a, dtype=float) for a in (X, Y, Z))
    valid = np.isfinite(X) & np.isfinite(Y) & np.isfinite(Z)
    grid = pv.StructuredGrid(np.where(valid, X, 0.0), np.where(valid, Y, 0.0),
                             np.where(valid, Z, 0.0))
    grid.point_data["X (mm)"] = np.where(valid, X, 0.0).ravel(order="F")
    keep = valid.ravel(order="F")
    if not keep.all():
        grid = grid.extract_points(keep, adjacent_cells=False)
    return grid.extract_surface(algorithm="dataset_surface", pass_pointid=False, pass_cellid=False)


class View3D(QWidget):
    """pyvistaqt interactor showing the target and the assembled shape.

    The interactor (a QOpenGLWidget) sits in this widget, directly in the
    main window, and this widget is made a native child window when first
    shown (:data:`EMBED_ENV` = ``direct`` leaves it an ordinary alien widget).

    Why native: with a QOpenGLWidget among its alien widgets, Qt composites
    the *whole* top-level through OpenGL on every repaint of any widget; in
    software GL (Mesa llvmpipe: Xvfb, VNC, X2Go) a 1500 x 920 composite costs
    18-60 ms, so each mouse move in the layout view and each label change of
    a live update paid it. As a native child, only this pane is composited
    through GL; a label repaint costs ~0.6 ms again (docs/gui.md).

    Why not the former top-level embedded with ``createWindowContainer``:
    under Mesa on X it never reached the screen -- the pane stayed black
    ("QOpenGLWidget: No fbo, cannot render") while ``grab()``, an offscreen
    render, looked fine. tests/gui/test_screen.py reads the X screen itself.

    Under software GL a render costs tens of ms and is the dearest part of a
    live update, so the view renders cheaply and once: no multisampling, no
    order-independent translucency or depth peeling (the one translucent
    actor, the target surface, is simply blended), redraws copy coordinates
    into the drawn PolyData, and :meth:`render` only schedules a repaint of
    the GL widget -- its paint renders the scene exactly once, however many
    changes came before it. (``plotter.render()`` would render now *and*
    again in the repaint its finished frame schedules.)
    """

    rendered = Signal()  # after each redraw of the assembled shape

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        # opaque: each render repaints this widget, and a transparent one had
        # the main window repaint its background under it first (the window
        # is composited through OpenGL: the dearest repaint there is)
        self.setAutoFillBackground(True)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plotter = QtInteractor(self, auto_update=False, multi_samples=0)
        self.plotter.interactor.setObjectName("view3d-gl")
        self.plotter.interactor.setMinimumSize(200, 200)
        layout.addWidget(self.plotter.interactor)
        ren_win = self.plotter.ren_win
        ren_win.SetMultiSamples(0)
        ren_win.SetLineSmoothing(False)
        ren_win.SetPolygonSmoothing(False)
        renderer = self.plotter.renderer
        renderer.SetUseDepthPeeling(False)
        renderer.SetUseOIT(False)
        self.plotter.set_background("white")
        self.plotter.add_axes(xlabel="X", ylabel="Y", zlabel="Z")
        self._surface_actor = None
        self._target_actor = None
        self._target_mesh: pv.PolyData | None = None
        self._ribbon_mesh: pv.PolyData | None = None
        self._ribbon_actor = None
        self._wedge_mesh: pv.PolyData | None = None
        self._wedge_actor = None
        self._best_actor = None
        self._thin_mesh: pv.PolyData | None = None
        # the faces each strip mesh was built with, to compare a live update's
        # topology without converting the mesh's cell array back
        self._ribbon_faces: np.ndarray | None = None
        self._thin_faces: np.ndarray | None = None
        self._target_cells: np.ndarray | None = None
        self._ribbon_views: tuple = ()
        self._thin_views: tuple = ()
        self._thin_actor = None
        self._thin_visible = True
        self._camera_set = False
        self._closed = False
        self._fast = False
        self.draw_count = 0  # redraws of the assembled shape (tests, rate measurement)
        self.in_place_count = 0  # of which updated existing PolyData in place

    def showEvent(self, event: QShowEvent) -> None:
        # native on first show, not in __init__: a native child created before
        # the main window has laid out its docks makes Qt create the top-level
        # early, and the docks then ignore the window's resizeDocks sizes
        if wants_native_window() and not self.testAttribute(Qt.WidgetAttribute.WA_NativeWindow):
            self.setAttribute(Qt.WidgetAttribute.WA_NativeWindow)
        super().showEvent(event)

    def sizeHint(self) -> QSize:
        return QSize(720, 640)  # the central pane gets the room the docks leave

    @property
    def is_native(self) -> bool:
        """True when the view is its own native child window (see the class docstring)."""
        return self.testAttribute(Qt.WidgetAttribute.WA_NativeWindow)

    # -- content -----------------------------------------------------------
    def set_surface(self, X: np.ndarray, Y: np.ndarray, Z: np.ndarray) -> None:
        """Draw the target surface translucent, coloured by X."""
        if self._surface_actor is not None:
            self.plotter.remove_actor(self._surface_actor, render=False)
        mesh = surface_mesh(X, Y, Z)
        self._surface_actor = self.plotter.add_mesh(
            mesh, scalars="X (mm)", cmap="viridis", opacity=0.35, show_scalar_bar=False,
            name="surface", render=False, pickable=False,
        )
        if not self._camera_set:
            self.set_camera("iso")
            self._camera_set = True
        self.render()

    def set_target_lines(self, lines: list[np.ndarray], render: bool = True) -> None:
        """Draw the target centroid lines (black, on the surface)."""
        arrays = lines_arrays(lines)
        old = self._target_mesh
        if arrays is not None and old is not None and old.n_points == len(arrays[0]) \
                and np.array_equal(self._target_cells, arrays[1]):
            if not np.array_equal(old.points, arrays[0]):
                old.points[:] = arrays[0]  # same topology: move the drawn lines in place
                old.Modified()
            if render:
                self.render()
            return
        if self._target_actor is not None:
            self.plotter.remove_actor(self._target_actor, render=False)
            self._target_actor = None
        self._target_mesh = None
        if arrays is not None:
            mesh = pv.PolyData(arrays[0], lines=arrays[1])
            self._target_mesh = mesh
            self._target_cells = arrays[1]
            self._target_actor = self.plotter.add_mesh(
                mesh, color="black", line_width=2, name="target", render=False
            )
        if render:
            self.render()

    def set_ribbons(self, ribbons: list[RibbonDraw], wedges: list[WedgeDraw] = (),
                    render: bool = True) -> None:
        """Draw the assembled ribbons (strip meshes coloured by U1) and the wedges."""
        arrays = strip_arrays(ribbons)
        if arrays is not None and _same_topology(self._ribbon_mesh, arrays[0], arrays[1],
                                                 self._ribbon_faces):
            # same topology: copy coordinates, normals and colours into the drawn
            # mesh (no PolyData is built for a live update, no actor replaced)
            points, u1, normals = self._ribbon_views
            points[:] = arrays[0]
            u1[:] = arrays[2]
            normals[:] = arrays[3]
            self._ribbon_mesh.Modified()
            self.in_place_count += 1
        elif arrays is not None:
            new = strip_mesh(ribbons)
            if self._ribbon_actor is not None:
                self.plotter.remove_actor(self._ribbon_actor, render=False)
            self._ribbon_mesh = new
            self._ribbon_faces = arrays[1]
            # the mesh carries its own normals: smooth (Gouraud) shading without
            # pyvista's smooth_shading, which would draw a copy of the mesh
            self._ribbon_actor = self.plotter.add_mesh(
                new, scalars="U1 (mm)", cmap="coolwarm", name="ribbons", render=False,
                scalar_bar_args={"title": "U1 (mm)", "vertical": True, "fmt": "%.1f",
                                 "position_x": 0.86, "position_y": 0.2},
            )
            self._ribbon_actor.GetProperty().SetInterpolationToGouraud()
            # numpy views of the drawn arrays (their writes mark the VTK arrays
            # modified): pyvista's property lookups were ~1/3 of an in-place update
            self._ribbon_views = (new.points, new.point_data["U1 (mm)"],
                                  new.point_data["Normals"])
        if self._ribbon_mesh is not None and arrays is not None:
            u = arrays[2]
            lo, hi = float(np.min(u)), float(np.max(u))
            if -0.05 < lo < 0.0:
                lo = 0.0  # a bonded end's round-off below the substrate reads "-0.0" at %.1f
            self.plotter.update_scalar_bar_range((lo, hi if hi > lo else lo + 1e-9))
        self._set_thin(ribbons)
        self._set_wedges(list(wedges))
        if render:
            self.render()
        self.draw_count += 1
        self.rendered.emit()

    def drawn_ribbon_points(self) -> np.ndarray | None:
        """The coordinates the ribbons actor draws (tests): its mapper's dataset."""
        if self._ribbon_actor is None:
            return None
        return np.array(self._ribbon_actor.mapper.dataset.points)

    def _set_thin(self, ribbons: list[RibbonDraw]) -> None:
        arrays = thin_layer_arrays(ribbons)
        old = self._thin_mesh
        if arrays is not None and _same_topology(old, arrays[0], arrays[1], self._thin_faces):
            points, normals = self._thin_views  # same strips: move them in place
            points[:] = arrays[0]
            normals[:] = arrays[3]
            old.Modified()
            return
        if self._thin_actor is not None:
            self.plotter.remove_actor(self._thin_actor, render=False)
            self._thin_actor = None
        self._thin_mesh = None
        if arrays is not None:
            mesh = thin_layer_mesh(ribbons)
            self._thin_mesh = mesh
            self._thin_faces = arrays[1]
            self._thin_actor = self.plotter.add_mesh(
                mesh, color=THIN_COLOUR, scalars=None, name="thin-layer", render=False,
                show_scalar_bar=False,
            )
            self._thin_actor.GetProperty().SetInterpolationToGouraud()
            self._thin_views = (mesh.points, mesh.point_data["Normals"])
            self._thin_actor.SetVisibility(self._thin_visible)

    def set_thin_layer_visible(self, on: bool) -> None:
        """Show or hide the sandwich's thin layer (drawn only for designs that have one)."""
        self._thin_visible = bool(on)
        if self._thin_actor is not None:
            self._thin_actor.SetVisibility(self._thin_visible)
        self.render()

    @property
    def thin_layer_shown(self) -> bool:
        """Whether a thin layer is drawn and visible now (tests)."""
        return self._thin_actor is not None and bool(self._thin_actor.GetVisibility())

    def drawn_thin_points(self) -> np.ndarray | None:
        """The coordinates the thin layer's actor draws (tests)."""
        if self._thin_actor is None:
            return None
        return np.array(self._thin_actor.mapper.dataset.points)

    def _set_wedges(self, wedges: list[WedgeDraw]) -> None:
        old = self._wedge_mesh
        if wedges and old is not None and old.n_points == 8 * len(wedges):
            old.points[:] = wedge_points(wedges)  # same boxes: move them in place
            old.Modified()
            return
        if self._wedge_actor is not None:
            self.plotter.remove_actor(self._wedge_actor, render=False)
            self._wedge_actor = None
        self._wedge_mesh = None
        if wedges:
            mesh = wedges_mesh(wedges)
            self._wedge_mesh = mesh
            self._wedge_actor = self.plotter.add_mesh(
                mesh, color="#c8a060", name="wedges", render=False
            )

    def set_best(self, lines: list[np.ndarray] | None) -> None:
        """The optimiser's best design so far, as thin green centroid lines."""
        if self._best_actor is not None:
            self.plotter.remove_actor(self._best_actor, render=False)
            self._best_actor = None
        if lines:
            mesh = lines_mesh(lines)
            if mesh.n_points:
                self._best_actor = self.plotter.add_mesh(
                    mesh, color="#10a010", line_width=3, name="best", render=False
                )
        self.render()

    def set_fast(self, on: bool) -> None:
        """Level of detail while a handle is dragged: render fewer pixels.

        Software GL pays per pixel, so during a drag the scene is rendered at
        FAST_SCALE of the widget's resolution and the widget's blit stretches
        it to full size (a little soft); the release renders full size again.
        """
        if on == self._fast or self._closed:
            return
        self._fast = on
        widget = self.plotter.interactor
        scale = FAST_SCALE if on else 1.0
        dpr = widget.devicePixelRatioF()
        w = max(1, round(widget.width() * dpr * scale))
        h = max(1, round(widget.height() * dpr * scale))
        iren = self.plotter.ren_win.GetInteractor()
        if iren is not None:
            iren.UpdateSize(w, h)
        else:
            self.plotter.ren_win.SetSize(w, h)
        self.render()

    def render(self) -> None:
        """Schedule one render: the GL widget's next paint draws the scene."""
        if not self._closed:
            self.plotter.interactor.update()

    def clear_ribbons(self) -> None:
        for actor in (self._ribbon_actor, self._wedge_actor, self._thin_actor):
            if actor is not None:
                self.plotter.remove_actor(actor, render=False)
        self._ribbon_actor = self._wedge_actor = self._ribbon_mesh = self._wedge_mesh = None
        self._thin_actor = self._thin_mesh = None
        # the colour bar's range belongs to the ribbons just removed
        if "U1 (mm)" in self.plotter.scalar_bars:
            self.plotter.remove_scalar_bar("U1 (mm)", render=False)
        self.render()

    # -- camera and output ---------------------------------------------------
    def set_camera(self, name: str) -> None:
        vector, up = CAMERAS[name]
        self.plotter.view_vector(vector, viewup=up)
        self.plotter.reset_camera(render=False)
        self.render()

    def screenshot(self, path: str | Path) -> None:
        """Save the 3D view alone as a PNG."""
        self.plotter.render()
        self.plotter.interactor.grab().save(str(path))

    def close_view(self) -> None:
        """Finalize VTK before the widget goes (pyvistaqt's close order)."""
        self._closed = True
        # drop the drawn meshes and the numpy views into their arrays, which
        # hold the VTK arrays: whatever still refers to this view after it
        # closes must not keep VTK data alive
        self._ribbon_views = self._thin_views = ()
        self._ribbon_faces = self._thin_faces = self._target_cells = None
        self._ribbon_mesh = self._thin_mesh = self._target_mesh = self._wedge_mesh = None
        self._surface_actor = self._target_actor = self._ribbon_actor = None
        self._wedge_actor = self._best_actor = self._thin_actor = None
        # a paint still queued by render() must not reach a finalized render
        # window (an intermittent abort in teardown): stop updates and hide
        # the view's window before VTK lets go of its context
        self.plotter.interactor.setUpdatesEnabled(False)
        self.plotter.interactor.hide()
        self.plotter.close()
