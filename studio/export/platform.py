"""One printable platform: every wedge of a design merged with a ring (or plate)
under them and three registration marks, as a single watertight body.

Neighbouring wedges of a central design always overlap at the rim (each end's
width pi rho / n is the arms' spacing there), so separate wedges cannot be
printed where they stand. The platform is their boolean union (manifold3d,
which keeps the result manifold where faces are coplanar, as every wedge's
base and the ring's underside are) with:

- each wedge clipped to the Voronoi cell of its end point (in Y-Z, grown by
  10 um): past the ridge where two face planes meet, a neighbour's convex
  solid rises in front of a face and would bury part of its bonded region.
- a ring of ``thickness`` (2 mm, below the 5 mm of material under every face,
  so no bonding face is touched) over the convex hull of all wedge footprints
  grown by a flange that carries the marks; its hole keeps 2 mm from the
  hull's edge and from every footprint, so each wedge stands on it whole.
  Where no hole at least 10 mm wide and 100 mm^2 is left (one ribbon, sites
  near the centre) it is a plate.
- three plus-shaped marks (the precursor's 6 mm / 0.8 mm plus) raised
  ``mark_height`` on the flange at a quarter and a half of its perimeter from
  the first, so the platform cannot be set down turned; their centres are in
  the report for lining it up with the substrate.

Frame: the platform stands where the wedges stand after release, written with
the printer's axes (x = Y, y = Z, z = X; ``TO_PRINTER``, a proper rotation):
slicers take z as up, and every coordinate keeps its studio value.

Steep faces: a face's angle is between its outward normal and X. Up to 90 deg
the face is a wall leaning back or upright and prints upright without
supports; beyond 90 deg it overhangs and needs supports, whose scars land on
the bonding face. The hemisphere's rim needs exactly 90 deg: an upright wall,
printable, but with no margin (the slightest error tips it into an overhang)
and only the wall's side to press the ribbon's end against. ``faces="capped"``
turns every face steeper than ``max_angle`` about its end point to
``max_angle`` and reports the rotation it costs each end (the ribbon leaves
the face that much off its target tangent); ``"exact"`` keeps the design's
angles and flags the steep faces.
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass, field

import numpy as np
import trimesh

from studio.export.wedges import TO_PRINTER, XHAT, Wedge, WedgeOptions, _solid, _stl, check_mesh

#: mm, the narrowest hole worth cutting out of the ring, and mm^2 the smallest
HOLE_WIDTH = 10.0
HOLE_AREA = 100.0
#: mm by which neighbouring wedges' cells overlap (see _cells)
CELL_OVERLAP = 0.01
#: the face choices for steep ends (module docstring)
FACE_CHOICES = ("exact", "capped")


@dataclass(frozen=True)
class PlatformOptions:
    thickness: float = 2.0  # mm, the ring's height over the substrate
    flange: float = 9.0  # mm of ring beyond the footprints' hull (the marks sit there)
    mark_size: float = 6.0  # mm across a plus mark
    mark_arm: float = 0.8  # mm, a plus mark's arm width
    mark_height: float = 0.6  # mm the marks stand above the ring
    faces: str = "exact"  # "exact" or "capped" (module docstring)
    max_angle: float = float(np.radians(85.0))  # rad, the cap of "capped"


@dataclass(frozen=True)
class PlatformFace:
    """One bonding face as the platform carries it."""

    wedge: str
    normal: np.ndarray  # (3,) outward unit normal on the platform, studio frame
    face: np.ndarray  # (4, 3) corners, studio frame, mm
    angle: float  # rad between the carried normal and X
    error: float  # rad the face was turned from the design's (0 unless capped)
    clear: float = 1.0  # fraction of the bonded region left free by its neighbours


@dataclass
class Platform:
    mesh: trimesh.Trimesh  # printer frame (x = Y, y = Z, z = X), mm
    faces: list[PlatformFace]
    marks: list[np.ndarray]  # (2,) mark centres (Y, Z), mm
    ring: bool  # True for a ring, False for a plate
    problems: list[str] = field(default_factory=list)  # check_mesh's, plus a split body
    seconds: float = 0.0  # process CPU time to build it

    @property
    def steep(self) -> list[PlatformFace]:
        """Faces past 85 deg as carried (upright walls or overhangs)."""
        return [f for f in self.faces if f.angle > np.radians(85.0) + 1e-12]


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation of the rows of v about the unit axis (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + np.outer(v @ axis, axis) * (1 - c)


def carried_faces(wedges: list[Wedge], opt: PlatformOptions, wopt: WedgeOptions
                  ) -> list[tuple[PlatformFace, np.ndarray]]:
    """Each wedge's face as the platform carries it, with the convex solid's points."""
    out = []
    for w in wedges:
        n, face, angle, error = w.normal, w.face, w.face_angle, 0.0
        if opt.faces == "capped" and angle > opt.max_angle:
            axis = np.cross(n, XHAT)
            axis = axis / np.linalg.norm(axis)  # angle > 0, so n is not X
            error = angle - opt.max_angle
            n = _rotate(n[None, :], axis, error)[0]
            face = w.end_point + _rotate(face - w.end_point, axis, error)
            angle = opt.max_angle
        solid = _solid(face, n, wopt) if error else w.mesh
        out.append((PlatformFace(w.name, n, face, angle, error), np.asarray(solid.vertices)))
    return out


def _layout(footprints: list, opt: PlatformOptions):
    """The ring (or plate) polygon, whether it has a hole, and the mark centres."""
    from shapely.geometry import MultiPoint
    from shapely.ops import unary_union

    hull = MultiPoint(np.vstack(footprints)).convex_hull
    outer = hull.buffer(opt.flange, join_style="round")
    feet = unary_union([MultiPoint(f).convex_hull for f in footprints])
    # the hole keeps 2 mm from the hull's edge and from every footprint, so each
    # wedge stands on the ring whole; an opening by HOLE_WIDTH / 2 drops slots
    # too narrow to save material, and small holes are not cut
    hole = hull.buffer(-2.0).difference(feet.buffer(2.0))
    hole = hole.buffer(-0.5 * HOLE_WIDTH).buffer(0.5 * HOLE_WIDTH)
    hole = unary_union([g for g in getattr(hole, "geoms", [hole])
                        if not g.is_empty and g.area > HOLE_AREA])
    ring = not hole.is_empty
    region = outer.difference(hole) if ring else outer
    # marks on the flange's mid-line, at 0, 1/4 and 1/2 of its length: no turn
    # of the platform maps them onto themselves
    line = hull.buffer(0.5 * opt.flange, join_style="round").exterior
    marks = [np.array(line.interpolate(f, normalized=True).coords[0]) for f in (0.0, 0.25, 0.5)]
    return region, ring, marks


def _cells(sites: np.ndarray):
    """The Voronoi cell (shapely polygon, Y-Z) of each end point among all of them."""
    from shapely.geometry import Polygon, box

    lo, hi = sites.min(axis=0), sites.max(axis=0)
    big = float(np.max(hi - lo)) + 1000.0
    cells = []
    for i, p in enumerate(sites):
        cell = box(lo[0] - big, lo[1] - big, hi[0] + big, hi[1] + big)
        for j, q in enumerate(sites):
            d = q - p
            if j == i or float(np.linalg.norm(d)) < 1e-9:
                continue
            m, u = 0.5 * (p + q), d / np.linalg.norm(d)
            t = np.array([-u[1], u[0]])
            half = Polygon([m + 3 * big * t, m + 3 * big * t - 6 * big * u,
                            m - 3 * big * t - 6 * big * u, m - 3 * big * t])
            cell = cell.intersection(half)
        # grown by 10 um: neighbours that met only along the shared wall would
        # touch in single points, which an STL (bare triangles) cannot keep apart
        # (simplified first: where many bisectors meet in one point, as at a
        # symmetric design's centre, the cuts leave 1e-13 mm zigzags there
        # that GEOS's mitred buffer cannot join)
        cells.append(cell.simplify(1e-6).buffer(CELL_OVERLAP, join_style="mitre"))
    return cells


def _plus(centre: np.ndarray, size: float, arm: float) -> np.ndarray:
    h, a = 0.5 * size, 0.5 * arm
    return np.array([
        (a, a), (h, a), (h, -a), (a, -a), (a, -h), (-a, -h),
        (-a, -a), (-h, -a), (-h, a), (-a, a), (-a, h), (a, h),
    ]) + centre


def _rings(poly) -> list[np.ndarray]:
    """Outer rings counter-clockwise, holes clockwise, as manifold3d wants them."""
    from shapely.geometry.polygon import orient

    out = []
    for p in getattr(poly, "geoms", [poly]):
        p = orient(p, 1.0)
        out.append(np.asarray(p.exterior.coords)[:-1])
        out.extend(np.asarray(r.coords)[:-1] for r in p.interiors)
    return out


def build_platform(wedges: list[Wedge], wopt: WedgeOptions | None = None,
                   opt: PlatformOptions | None = None) -> Platform:
    """Union of every wedge, the ring under them and the marks, in the printer frame (mm)."""
    from manifold3d import CrossSection, Manifold, Mesh, OpType
    from shapely.geometry import Polygon

    if not wedges:
        raise ValueError("the design has no bonded ends: there is no platform to build")
    wopt = wopt or WedgeOptions()
    opt = opt or PlatformOptions()
    if opt.faces not in FACE_CHOICES:
        raise ValueError(f"platform faces must be one of {', '.join(FACE_CHOICES)}, "
                         f"got {opt.faces!r}")
    t0 = time.process_time()
    carried = carried_faces(wedges, opt, wopt)
    footprints = [pts[np.abs(pts[:, 0]) < 1e-9][:, 1:] for _, pts in carried]
    region, ring, marks = _layout(footprints, opt)
    cells = _cells(np.array([w.end_point[1:] for w in wedges]))
    tall = float(max(np.max(pts[:, 0]) for _, pts in carried)) + 10.0
    parts = []
    for (_, pts), cell in zip(carried, cells, strict=True):
        hull = Manifold.hull_points((pts @ TO_PRINTER.T).astype(np.float64))
        # a neighbour's hull rises in front of this face past the planes' ridge
        # and would bury part of it: each wedge keeps only its own cell
        parts.append(hull ^ CrossSection(_rings(cell)).extrude(tall).translate((0, 0, -1.0)))
    parts.append(CrossSection(_rings(region)).extrude(opt.thickness))
    for c in marks:
        plus = CrossSection(_rings(Polygon(_plus(c, opt.mark_size, opt.mark_arm))))
        # sunk 0.1 mm into the ring so the union fuses them through a volume
        parts.append(plus.extrude(opt.mark_height + 0.1).translate((0, 0, opt.thickness - 0.1)))
    body = Manifold.batch_boolean(parts, OpType.Add)
    if body.status().name != "NoError" or body.is_empty():
        raise ValueError(f"the platform's union failed ({body.status().name})")
    # collapse the zero-area slivers the union leaves where edges cross (slicers
    # and admesh count them as errors); 0.1 um is far below any printer's step
    body = body.simplify(1e-4)
    m: Mesh = body.to_mesh64() if hasattr(body, "to_mesh64") else body.to_mesh()
    mesh = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3].astype(float),
                           np.asarray(m.tri_verts), process=False)
    seconds = time.process_time() - t0
    # checked as the slicer reads it: an STL's float32 corners, welded by position
    written = trimesh.load(io.BytesIO(_stl(mesh)), file_type="stl")
    if not isinstance(written, trimesh.Trimesh):  # trimesh types it as any Geometry
        raise TypeError(f"the platform's STL read back as a {type(written).__name__}")
    problems = check_mesh(written)
    bodies = len(written.split(only_watertight=False))
    if bodies != 1:
        problems.append(f"{bodies} separate bodies, not one")
    faces = [_with_clear(f, mesh, wopt.margin) for f, _ in carried]
    return Platform(mesh, faces, marks, ring, problems, seconds)


def _with_clear(f: PlatformFace, mesh: trimesh.Trimesh, margin: float, k: int = 6
                ) -> PlatformFace:
    """The face with the fraction of a k x k grid over its bonded region (the
    face less ``margin`` mm all round) that is still platform surface facing
    along its normal: a neighbour's body buries the rest."""
    a, b, _, d = f.face
    mu = margin / max(float(np.linalg.norm(b - a)), 1e-12)
    mv = margin / max(float(np.linalg.norm(d - a)), 1e-12)
    grid = (np.arange(k) + 0.5) / k
    u, v = np.meshgrid(mu + (1 - 2 * mu) * grid, mv + (1 - 2 * mv) * grid)
    pts = a + u.reshape(-1, 1) * (b - a) + v.reshape(-1, 1) * (d - a)
    p = pts @ TO_PRINTER.T
    n = TO_PRINTER @ f.normal
    # facets facing along n in the face's plane (no spatial index needed: few)
    tri = mesh.triangles
    along = mesh.face_normals @ n > np.cos(np.radians(0.1))
    level = np.abs((tri[:, 0] - p[0]) @ n) < 1e-4
    cand = tri[along & level]
    ok = np.zeros(len(p), dtype=bool)
    for A, B, C in cand:
        m = np.column_stack([B - A, C - A])
        uv = np.linalg.lstsq(m, (p - A).T, rcond=None)[0]
        ok |= (uv.min(axis=0) >= -1e-9) & (uv.sum(axis=0) <= 1 + 1e-9)
    return PlatformFace(f.wedge, f.normal, f.face, f.angle, f.error, float(np.mean(ok)))


def platform_record(p: Platform) -> dict:
    """The platform as plain JSON (mm, mm^3, deg, s)."""
    return {
        "shape": "ring" if p.ring else "plate",
        "frame": "printer (x = Y, y = Z, z = X), at the released places",
        "triangles": int(len(p.mesh.faces)),
        "volume": float(p.mesh.volume),
        "bounds": np.round(p.mesh.bounds, 6).tolist(),
        "watertight": bool(p.mesh.is_watertight),
        "problems": list(p.problems),
        "marks": [[float(c[0]), float(c[1])] for c in p.marks],
        "seconds": p.seconds,
        "faces": [
            {"wedge": f.wedge, "angle_deg": float(np.degrees(f.angle)),
             "error_deg": float(np.degrees(f.error)), "normal": [float(x) for x in f.normal],
             "clear": f.clear}
            for f in p.faces
        ],
    }
