"""The flat precursor's cut outlines in the plane (Y, Z), mm.

Each ribbon's outline is the polygon of its two resampled edges joined by the
straight end caps; the framework's cut is the union of the ribbon polygons
(shapely), which joins them at the central joint and may leave holes between
arms (kept as separate closed contours). A kerf offsets the union outwards by
half the kerf with mitre joins, so the part keeps its drawn size after the beam
burns its width away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient

from studio.export.curves import CHORD_TOL, resample_edge
from studio.export.document import Design, Joint, Ribbon

#: default length of the clamped (bonded) region at each end, mm
BONDING_LENGTH = 2.0


@dataclass(frozen=True)
class RibbonOutline:
    """One ribbon's flat outline: the edges as cut and the polygon they close."""

    index: int
    left: np.ndarray  # (k, 2) resampled edge from end L to end R, mm
    right: np.ndarray  # (k', 2) resampled edge from end L to end R, mm
    polygon: Polygon


def ribbon_polygon(left: np.ndarray, right: np.ndarray) -> Polygon:
    """The closed outline left(L->R), end cap R, right(R->L), end cap L, counter-clockwise."""
    ring = np.vstack([left, right[::-1]])
    poly = Polygon(ring)
    if not poly.is_valid:
        raise ValueError("the ribbon outline crosses itself")
    return orient(poly, 1.0)


def thick_outline(rib: Ribbon, tol: float = CHORD_TOL) -> RibbonOutline:
    """The thick layer's outline (reduced widths w'), from the document's outline edges."""
    left = resample_edge(rib.left, tol)
    right = resample_edge(rib.right, tol)
    return RibbonOutline(rib.index, left, right, ribbon_polygon(left, right))


def thin_outline(rib: Ribbon, tol: float = CHORD_TOL) -> RibbonOutline:
    """The thin sandwich layer's outline: full widths w(S) about the flat centroid line."""
    half = 0.5 * rib.width_full[:, None]
    left = resample_edge(rib.centroid + half * rib.E2, tol)
    right = resample_edge(rib.centroid - half * rib.E2, tol)
    # keep the thick layer's side convention: the document's "left" edge side
    if np.mean(np.sum((rib.left - rib.centroid.mean(0)) * rib.E2.mean(0), axis=1)) < 0:
        left, right = right, left
    return RibbonOutline(rib.index, left, right, ribbon_polygon(left, right))


def contours(geom: Polygon | MultiPolygon) -> list[np.ndarray]:
    """Every boundary ring of a (multi)polygon as an open (k, 2) array: exteriors
    counter-clockwise, holes clockwise."""
    polys = list(geom.geoms) if isinstance(geom, MultiPolygon) else [geom]
    out: list[np.ndarray] = []
    for p in polys:
        if p.is_empty:
            continue
        p = orient(p, 1.0)
        out.append(np.asarray(p.exterior.coords)[:-1])
        out.extend(np.asarray(r.coords)[:-1] for r in p.interiors)
    return out


def joint_centre(design: Design, joint: Joint) -> np.ndarray:
    """Where the joint lies on the flat precursor: the mean of its members'
    flat nodes, which a rigid joint makes one point (Y, Z), mm."""
    by_index = {r.index: r for r in design.ribbons}
    return np.mean([by_index[r].centroid[k] for r, k in joint.members], axis=0)


def joint_hub(design: Design, joint: Joint, outlines: list[RibbonOutline]) -> Polygon | None:
    """The solid region of a joint the strategy cuts as one (None where it cuts
    none): the convex hull of its members' outlines within the joint radius of
    the joint's flat point, so the notches between arms there are filled and
    the joint is as rigid as the model assumes."""
    if joint.radius is None or not joint.solid:
        return None
    disc = Point(joint_centre(design, joint)).buffer(joint.radius, quad_segs=64)
    members = {r for r, _ in joint.members}
    pieces = [o.polygon.intersection(disc) for o in outlines if o.index in members]
    pieces = [p for p in pieces if not p.is_empty]
    if not pieces:
        return None
    return orient(shapely.unary_union(pieces).convex_hull, 1.0)


#: overlaps of two flat ribbons smaller than this are round-off of ribbons that
#: only touch (mm^2)
FUSE_AREA = 1e-3


def fused_pairs(
    design: Design, outlines: list[RibbonOutline]
) -> list[tuple[int, int, float, float]]:
    """Pairs of ribbons whose flat outlines overlap outside every joint region:
    (ribbon, ribbon, overlap area mm^2, farthest overlap from the joint mm).

    The cut is their union, so such ribbons come off the cutter fused along
    the overlap, a plate the frame model does not have. For a framework whose
    ribbons are not copies of one, neighbours that tile the target surface
    need not tile the plane.
    """
    from shapely.strtree import STRtree

    regions = [Point(joint_centre(design, j)).buffer(j.radius, quad_segs=64)
               for j in design.joints if j.radius is not None]
    centres = [joint_centre(design, j) for j in design.joints] or [np.zeros(2)]
    keep_out = shapely.unary_union(regions) if regions else None
    polys = [o.polygon for o in outlines]
    tree = STRtree(polys)
    out = []
    for i, p in enumerate(polys):
        for j in sorted(int(k) for k in tree.query(p)):
            if j <= i:
                continue
            x = p.intersection(polys[j])
            if keep_out is not None:
                x = x.difference(keep_out)
            if x.area > FUSE_AREA:
                pts = np.vstack([np.asarray(g.exterior.coords)
                                 for g in getattr(x, "geoms", [x]) if hasattr(g, "exterior")])
                reach = float(min(np.hypot(*(pts - c).T).max() for c in centres))
                out.append((outlines[i].index, outlines[j].index, float(x.area), reach))
    return out


def union(outlines: list[RibbonOutline], kerf: float = 0.0,
          hubs: list[Polygon] | None = None) -> Polygon | MultiPolygon:
    """The framework's cut region: the ribbons and the joint hubs united, offset
    by kerf/2 (mm)."""
    geom = shapely.unary_union([o.polygon for o in outlines] + list(hubs or []))
    if kerf > 0:
        geom = geom.buffer(0.5 * kerf, join_style="mitre", mitre_limit=4.0)
    return geom


def _interp_centroid(rib: Ribbon, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Point and unit tangent of the flat centroid line at arc length s (mm)."""
    p = np.array([np.interp(s, rib.S, rib.centroid[:, j]) for j in range(2)])
    t_all = np.gradient(rib.centroid, rib.S, axis=0)
    t = np.array([np.interp(s, rib.S, t_all[:, j]) for j in range(2)])
    return p, t / np.linalg.norm(t)


def bonding_patch(
    rib: Ribbon, outline: RibbonOutline, end: str, length: float = BONDING_LENGTH
) -> Polygon:
    """The clamped region at one end: the ribbon's own outline within ``length`` (mm)
    of the end cap, measured along the centroid line and cut square to it."""
    s_end = rib.S[0] if end == "L" else rib.S[-1]
    s_cut = s_end + length if end == "L" else s_end - length
    c, t = _interp_centroid(rib, s_cut)
    if end == "L":
        t = -t  # the kept side is the one the end lies on
    n = np.array([-t[1], t[0]])
    big = 4.0 * (length + float(np.max(rib.width)) + 1.0)
    half_plane = Polygon([c + big * n, c + big * n + big * t, c - big * n + big * t, c - big * n])
    end_mid = 0.5 * ((outline.left[0] + outline.right[0]) if end == "L"
                     else (outline.left[-1] + outline.right[-1]))
    local = Point(end_mid).buffer(length + float(np.max(rib.width)), quad_segs=32)
    patch = outline.polygon.intersection(half_plane).intersection(local)
    if isinstance(patch, MultiPolygon):
        # the piece that holds the end cap
        patch = min(patch.geoms, key=lambda g: g.distance(Point(end_mid)))
    return orient(patch, 1.0)


def registration_marks(
    bounds: tuple[float, float, float, float], gap: float = 8.0, size: float = 6.0,
    arm: float = 0.8,
) -> list[np.ndarray]:
    """Three plus-shaped closed marks outside ``bounds`` (minx, miny, maxx, maxy), mm.

    Three corners, not four, so a layer cannot be aligned mirrored or turned.
    The same bounds give the same marks in every file of one export.
    """
    minx, miny, maxx, maxy = bounds
    centres = [(minx - gap, miny - gap), (maxx + gap, miny - gap), (minx - gap, maxy + gap)]
    h, a = 0.5 * size, 0.5 * arm
    plus = np.array([
        (a, a), (h, a), (h, -a), (a, -a), (a, -h), (-a, -h),
        (-a, -a), (-h, -a), (-h, a), (-a, a), (-a, h), (a, h),
    ])
    return [plus + np.asarray(c) for c in centres]


def framework_outlines(design: Design, tol: float = CHORD_TOL) -> list[RibbonOutline]:
    """The thick layer's outline of every ribbon."""
    return [thick_outline(r, tol) for r in design.ribbons]


def thin_outlines(design: Design, tol: float = CHORD_TOL) -> list[RibbonOutline]:
    """The thin layer's outline of every ribbon."""
    return [thin_outline(r, tol) for r in design.ribbons]
