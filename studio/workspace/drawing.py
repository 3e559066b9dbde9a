"""What the views draw of a design: its build, the cutting lines, the target
and flat outlines, the wedges and the assembled ribbons, as plain arrays (this
runs on the live worker thread: no Qt, no VTK)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from studio.workspace.documents import design_of, strategy_of, surface_of
from studio.workspace.errors import DesignProblem, design_error
from studio.workspace.model import RibbonDraw, WedgeDraw


def build(doc: Any):
    """The document's framework (its strategy's build; DesignProblem if invalid)."""
    design = design_of(doc)
    try:
        return strategy_of(design).build(design, surface_of(doc))
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc


#: samples of one cutting line drawn in the layout
CUT_SAMPLES = 65


def cutting_lines(design: Any, surface: Any = None) -> list[np.ndarray]:
    """Every ribbon's two cutting lines projected on YZ, (CUT_SAMPLES, 2) mm
    each, ribbon by ribbon (the caged strategy's splines through A, B, O, C, D);
    empty for a strategy whose ribbons have no cutting lines of their own."""
    design = design_of(design)
    strategy = getattr(design, "strategy", "")
    if strategy not in ("caged", "sliced"):
        return []
    if strategy == "sliced":
        from studio.design.sliced_build import check_layout as sliced_layout

        def check_layout(d, s):
            return sliced_layout(d, s)[:2]
    else:
        from studio.design.caged_build import check_layout

    surface = surface_of(design) if surface is None else surface
    try:
        _, layouts = check_layout(design, surface)
    except Exception:  # noqa: BLE001 - a layout that cannot even be interpolated: its build says why
        return []
    out = []
    for lay in layouts:
        u = np.linspace(lay.knots[0], lay.knots[-1], CUT_SAMPLES)
        out += [np.asarray(spl(u), dtype=float) for spl in lay.splines]
    return out


def design_drawing(built: Any) -> dict:
    """Layout and 3D drawings of the target, precursor, cutting lines and wedges
    of a built design (a FrameworkBuild)."""
    design = getattr(built, "design", None)
    cuts = cutting_lines(design) if design is not None else []
    sandwich = design is not None and is_sandwich(design)
    centroid_2d, target_3d, precursor, thin, wedges = [], [], [], [], []
    for r in built.ribbons:
        pts = np.asarray(r.target.points, dtype=float)
        target_3d.append(pts)
        centroid_2d.append(pts[:, 1:3])
        p = r.precursor
        left = np.asarray(p.outline_left, dtype=float)[:, 1:3]
        right = np.asarray(p.outline_right, dtype=float)[:, 1:3]
        precursor.append(np.vstack([left, right[::-1]]))
        if sandwich:
            thin.append(_thin_outline(r))
        for end in r.ends:
            wedges.append(_wedge(r, end))
    return {"centroid_2d": centroid_2d, "target_3d": target_3d, "precursor": precursor,
            "thin_precursor": thin, "wedges": wedges, "cutting_2d": cuts}


def is_sandwich(doc: Any) -> bool:
    """Whether the design narrows its ribbons below eq. 8's width (the two width
    variables or a width profile), so that a thin full-width layer is cut too
    and closes the gaps the narrower ribbons leave (Sec. 2.5.1)."""
    design = design_of(doc)
    return (getattr(design, "widths", None) is not None
            or getattr(design, "width_profile", None) is not None)


def _thin_outline(ribbon) -> np.ndarray:
    """The thin layer's flat outline of one ribbon, closed (M, 2) of (y, z) mm:
    the flat centroid +- w/2 along E2 at the full width w of eq. 8, at the nodes
    (the width is piecewise smooth between them)."""
    p = ribbon.precursor
    pts = np.asarray(p.points, dtype=float)[:, 1:3]
    half = 0.5 * np.asarray(ribbon.target.width, dtype=float)[:, None]
    e2 = np.asarray(p.E2, dtype=float)[:, 1:3]
    return np.vstack([pts + half * e2, (pts - half * e2)[::-1]])


def precursor_cut(outlines: list[np.ndarray]) -> list[np.ndarray]:
    """What the laser cuts of one layer: the ribbons' closed outlines (M, 2) mm
    united at the joint, as the export's CUT_THICK/CUT_THIN (studio.export),
    every boundary ring an open (k, 2) array (exteriors first of each part)."""
    import shapely
    from shapely.geometry import Polygon

    from studio.export.outline import contours

    polys = [Polygon(o).buffer(0) for o in outlines if len(o) >= 3]
    if not polys:
        return []
    return contours(shapely.unary_union(polys))


def _wedge(ribbon, end) -> WedgeDraw:
    """A box on the platform under a target end, tilted by the wedge's incline.

    Drawn only: its length runs along the end tangent projected on YZ, its
    height is along X, and it is turned by the end's rotation vector (the
    incline alpha about the axis V) so the designer sees which way each wedge
    tilts.
    """
    t = ribbon.target
    i = 0 if end.name == "L" else -1
    e3 = np.asarray(t.e3[i], dtype=float)
    along = np.array([0.0, e3[1], e3[2]])
    along = along / (np.linalg.norm(along) or 1.0)
    height = np.array([1.0, 0.0, 0.0])
    across = np.cross(height, along)
    axes = np.vstack([along, across, height])
    rot = np.asarray(end.rotation, dtype=float)
    angle = float(np.linalg.norm(rot))
    if angle > 0.0:
        axes = axes @ _rotation_matrix(rot / angle, angle).T
    w = float(t.width[i]) if len(t.width) else 1.0
    size = (0.03 * t.Ls + 0.3, w, 0.012 * t.Ls + 0.2)
    center = np.asarray(end.target_point, dtype=float) - 0.5 * size[2] * axes[2]
    return WedgeDraw(center=center, axes=axes, size=size)


def _rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def ribbons_to_draw(sim: Any) -> list[RibbonDraw]:
    out = []
    build_ = getattr(sim, "build", None)
    full = None
    if build_ is not None and is_sandwich(sim.design):
        # the thin layer is cut at eq. 8's width of each ribbon's own target
        full = [np.asarray(b.target.width, dtype=float) for b in build_.ribbons]
    for k, r in enumerate(sim.ribbons):
        triads = np.asarray(r.triads, dtype=float)
        out.append(RibbonDraw(points=np.asarray(r.points, dtype=float), e2=triads[:, :, 1],
                              width=np.asarray(r.width, dtype=float),
                              u1=np.asarray(r.u1, dtype=float),
                              width_full=None if full is None else full[k]))
    return out
