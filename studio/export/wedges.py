"""Wedge bonding platforms (Sec. 2.3, Fig. 1(d)): one printed block per bonded end.

Conventions (mm, rad; studio frame, X up, the substrate the plane X = 0):
- The bonding face is the wedge's top face the ribbon's underside is bonded
  to. The flat ribbon's underside faces the substrate (-X); the end rotation
  turns it to e1 when E1 = -X (DESIGN.md, eq. 3), so the face's normal line is
  the target e1 at that end and its outward normal (into the ribbon) is -e1
  (+e1 for a document whose flat E1 is +X).
- The face is a rectangle in the end's target frame: along the ribbon (e3)
  from ``margin`` beyond the end to ``bonding_length + margin`` into the ribbon,
  across (e2) the end's widest layer plus ``margin`` on each side.
- All faces are lifted by one height H, the least that leaves ``min_thickness``
  of material under the lowest face corner of every wedge: the assembled shape
  stands H higher than the target, unchanged otherwise.
- The solid is the convex hull of the face and its footprint on the substrate,
  extended backwards (away from the face, along the horizontal part of the
  face normal) by a back depth, so a steep face still stands on a broad base.
- The face angle is the angle between the outward normal and X (0 flat, 90 deg
  a vertical wall). Above ``max_angle`` (default 85 deg) the face is flagged
  "steep": the file is still written, with ``_STEEP`` in its name, and the flag
  is in the summary and the report. Beyond 90 deg the face overhangs (flag
  "overhang"); it is written likewise but needs print supports.
- The design's end ``twist`` (about e1) is what an inclined face cannot
  build: the ribbon lands on the face turned by it from the target e3. Past
  ``max_twist`` (1 deg) the wedge is flagged "twist".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from studio.design.fileio import atomic_write
from studio.export.document import Design, End, Ribbon
from studio.export.outline import BONDING_LENGTH

XHAT = np.array([1.0, 0.0, 0.0])
#: studio frame (X up) -> printer frame (Z up): (x, y, z) = (Y, Z, X), a proper rotation
TO_PRINTER = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class WedgeOptions:
    bonding_length: float = BONDING_LENGTH  # mm along the ribbon
    margin: float = 1.0  # mm around the bonding region
    min_thickness: float = 5.0  # mm of material under the lowest face corner
    max_angle: float = np.radians(85.0)  # rad, steeper faces are flagged
    bed_spacing: float = 5.0  # mm between wedges on the print bed
    #: rad; a larger twist (about e1, which no wedge builds) is flagged
    max_twist: float = np.radians(1.0)


@dataclass(frozen=True)
class Wedge:
    """One bonding platform, in the studio frame at its released (target) place."""

    ribbon: int
    end: str
    name: str
    end_point: np.ndarray  # (3,) where the ribbon end sits on the face (target + H X), mm
    normal: np.ndarray  # (3,) outward unit normal of the bonding face
    face: np.ndarray  # (4, 3) face corners, mm
    face_angle: float  # rad between the normal and X
    width: float  # mm, the end's width the face carries
    mesh: trimesh.Trimesh
    flags: tuple[str, ...] = ()
    axis: np.ndarray | None = None  # document's rotation axis V
    incline: float | None = None  # document's incline, rad
    twist: float | None = None  # document's twist, rad
    rotation: np.ndarray | None = None  # document's rotation vector, rad

    @property
    def footprint(self) -> np.ndarray:
        """The wedge's outline on the substrate as (Y, Z) points, counter-clockwise."""
        from scipy.spatial import ConvexHull

        v = self.mesh.vertices
        base = v[np.abs(v[:, 0]) < 1e-9][:, 1:]
        hull = ConvexHull(base)
        return base[hull.vertices]


@dataclass
class WedgeSet:
    wedges: list[Wedge]
    lift: float  # H, mm
    files: dict[str, Path] = field(default_factory=dict)


def _end_width(rib: Ribbon, end: End) -> float:
    k = int(np.argmin(np.abs(rib.S - end.S)))
    return float(max(rib.width[k], rib.width_full[k]))


def face_normal(end: End) -> np.ndarray:
    """Outward normal of the bonding face: the rotated top side of the flat ribbon."""
    sign = 1.0 if float(end.E1 @ XHAT) > 0 else -1.0
    return sign * end.e1


def _face_corners(rib: Ribbon, end: End, opt: WedgeOptions) -> np.ndarray:
    """Face corners relative to the (unlifted) target end point."""
    inward = end.e3 if end.name == "L" else -end.e3
    half = 0.5 * _end_width(rib, end) + opt.margin
    a0, a1 = -opt.margin, opt.bonding_length + opt.margin
    return np.array([
        a0 * inward - half * end.e2,
        a1 * inward - half * end.e2,
        a1 * inward + half * end.e2,
        a0 * inward + half * end.e2,
    ])


def _solid(face: np.ndarray, n: np.ndarray, opt: WedgeOptions) -> trimesh.Trimesh:
    base = face * np.array([0.0, 1.0, 1.0])
    nh = n * np.array([0.0, 1.0, 1.0])
    nh_len = float(np.linalg.norm(nh))
    if nh_len <= 1e-6:  # a level face: a box under it
        pts = [face, base]
    else:
        m = nh / nh_len
        # The hull keeps the face only if every other point lies behind its
        # plane. A corner's foot (X = 0) does when the face looks up; for an
        # overhang (n_X < 0) it must move back by X n_X / |n_h| and a little more.
        shift = np.maximum(0.0, face[:, 0] * -n[0] / nh_len)
        if n[0] < 0:
            shift = shift + 0.5
        front = base - shift[:, None] * m
        # and a base deep enough to stand on, whatever the face angle
        back = base - (float(shift.max()) + opt.min_thickness + 1.0) * m
        pts = [face, front, back]
    hull = trimesh.convex.convex_hull(np.vstack(pts))
    hull.fix_normals()
    return hull


def build_wedges(design: Design, opt: WedgeOptions | None = None) -> WedgeSet:
    """One wedge per bonded end of every ribbon, lifted together by H."""
    opt = opt or WedgeOptions()
    items = []
    lift = 0.0
    for rib in design.ribbons:
        for end in rib.ends:
            rel = _face_corners(rib, end, opt)
            lowest = float(np.min(end.target_point[0] + rel[:, 0]))
            lift = max(lift, opt.min_thickness - lowest)
            items.append((rib, end, rel))
    wedges = []
    for rib, end, rel in items:
        n = face_normal(end)
        p = end.target_point + lift * XHAT
        face = p + rel
        angle = float(np.arccos(np.clip(n @ XHAT, -1.0, 1.0)))
        flags = []
        if angle > opt.max_angle:
            flags.append("steep")
        if angle > np.pi / 2 + 1e-9:
            flags.append("overhang")
        if end.twist is not None and abs(end.twist) > opt.max_twist:
            flags.append("twist")
        steep = "steep" in flags
        name = f"wedge_r{rib.index}_{end.name}" + ("_STEEP" if steep else "")
        wedges.append(
            Wedge(
                ribbon=rib.index, end=end.name, name=name, end_point=p, normal=n, face=face,
                face_angle=angle, width=_end_width(rib, end), mesh=_solid(face, n, opt),
                flags=tuple(flags), axis=end.axis, incline=end.incline, twist=end.twist,
                rotation=end.rotation,
            )
        )
    return WedgeSet(wedges, lift)


def check_mesh(mesh: trimesh.Trimesh) -> list[str]:
    """What is wrong with a mesh meant for printing (empty when nothing)."""
    problems = []
    if not mesh.is_watertight:
        problems.append("not watertight")
    if not mesh.is_winding_consistent:
        problems.append("inconsistent winding")
    if not mesh.volume > 0:
        problems.append("non-positive volume (normals inward)")
    if np.any(mesh.area_faces < 1e-10):
        problems.append("degenerate facets")
    return problems


def overlaps(wedges: list[Wedge], min_area: float = 1e-6) -> list[tuple[str, str, float]]:
    """Pairs of wedges whose footprints overlap where they stand after release
    (name, name, area in mm^2): such neighbours must be merged or narrowed."""
    from shapely.geometry import Polygon
    from shapely.strtree import STRtree

    polys = [Polygon(w.footprint) for w in wedges]
    tree = STRtree(polys)
    out = []
    for i, p in enumerate(polys):
        for j in tree.query(p):
            j = int(j)
            if j > i:
                a = float(p.intersection(polys[j]).area)
                if a > min_area:
                    out.append((wedges[i].name, wedges[j].name, a))
    return out


def print_bed(wedges: list[Wedge], spacing: float = 5.0) -> trimesh.Trimesh:
    """All wedges turned Z up and laid out on a grid, bases on z = 0 (mm)."""
    placed = []
    boxes = []
    for w in wedges:
        m = w.mesh.copy()
        T = np.eye(4)
        T[:3, :3] = TO_PRINTER
        m.apply_transform(T)
        boxes.append(m.bounds)
        placed.append(m)
    if not placed:
        return trimesh.Trimesh()
    cell = max(float(np.max(b[1, :2] - b[0, :2])) for b in boxes) + spacing
    cols = int(np.ceil(np.sqrt(len(placed))))
    for i, (m, b) in enumerate(zip(placed, boxes, strict=True)):
        r, c = divmod(i, cols)
        m.apply_translation([c * cell - b[0, 0], r * cell - b[0, 1], -b[0, 2]])
    bed = trimesh.util.concatenate(placed)
    if not isinstance(bed, trimesh.Trimesh):  # trimesh types it as any Geometry
        raise TypeError(f"the print bed joined into a {type(bed).__name__}, not a mesh")
    return bed


def _stl(mesh: trimesh.Trimesh) -> bytes:
    """Binary STL bytes of mesh (trimesh's export is typed for every format)."""
    data = mesh.export(file_type="stl")
    if not isinstance(data, bytes):
        raise TypeError(f"trimesh's STL export gave {type(data).__name__}, not bytes")
    return data


def write_wedges(ws: WedgeSet, out_dir: Path, spacing: float = 5.0) -> dict[str, Path]:
    """Binary STL per wedge (studio frame) and ``wedges_bed.stl`` (printer frame)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    for w in ws.wedges:
        path = out_dir / f"{w.name}.stl"
        atomic_write(path, _stl(w.mesh), "STL file")
        files[w.name] = path
    if ws.wedges:
        path = out_dir / "wedges_bed.stl"
        atomic_write(path, _stl(print_bed(ws.wedges, spacing)), "STL file")
        files["wedges_bed"] = path
    ws.files = files
    return files
