"""Compare a scan of the built part with the assembled design (issue 17, item 2).

A scan (a mesh or a point cloud, mm) is sampled to points, aligned rigidly to
the assembled ribbons of a solve document (docs/solve-json.md) and measured:
the distance of every scan point to the ribbons (as surfaces of their cut
width) and to the target surface, and delta_C (eq. 9) taken from the scan
points nearest the ribbon centroids. docs/compare.md gives the method.

Why our own ICP rather than trimesh.registration.icp: trimesh's is plain
point-to-point ICP over every point, so a partial scan, stray points (the
substrate, a clamp) or a scan of a bigger area pull it off. Ours trims the
worst pairs each step and starts from several guesses built from the
bounding boxes and the substrate plane, since a scan comes in its own frame.
It still uses trimesh's exact point-triangle distance.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from studio.geometry.errors import StudioInputError

#: points a scan is sampled to (a mesh's surface, or a larger cloud thinned)
MAX_POINTS = 6000
#: fraction of correspondences kept at each ICP step (the rest are outliers)
TRIM = 0.9
#: a scan "overlaps" the design when this fraction of its points lie within
#: OVERLAP_GATE x the design's size after alignment
MIN_OVERLAP = 0.3
OVERLAP_GATE = 0.05
#: ... and this fraction of the ribbons' centroid nodes have a scan point as near
#: (a quadrant of a central design sees about 35 %)
MIN_SEEN = 0.25
#: file endings read as point clouds of whitespace/comma separated x y z
CLOUD_SUFFIXES = (".xyz", ".txt", ".pts", ".csv", ".asc")
MESH_SUFFIXES = (".stl", ".ply", ".obj", ".off", ".glb", ".gltf")


class ScanError(StudioInputError, ValueError):
    """A scan that cannot be read or compared; the message is one line."""


# ---------------------------------------------------------------- reading


def read_scan(path: str | Path, max_points: int = MAX_POINTS, seed: int = 0) -> np.ndarray:
    """Points (M, 3) in mm sampled from a scan file: a mesh's surface evenly
    (STL, PLY, OBJ, OFF) or a point cloud (PLY without faces, XYZ text).
    Refuses unreadable, empty or non-finite scans with one line."""
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.is_file():
        raise ScanError(f"scan {path}: no such file")
    if suffix in CLOUD_SUFFIXES:
        pts = _read_xyz(path)
    elif suffix in MESH_SUFFIXES:
        pts = _read_mesh(path, max_points, seed)
    else:
        raise ScanError(f"scan {path}: unknown format {suffix or '(no ending)'!r}; use "
                        "STL, PLY, OBJ, OFF or an XYZ point cloud")
    return _thin(_check_points(pts, path), max_points, seed)


def _read_xyz(path: Path) -> np.ndarray:
    rows = []
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScanError(f"scan {path}: cannot read it as text ({exc})") from None
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) < 3:
            raise ScanError(f"scan {path}: line {n} has {len(parts)} numbers, x y z needs 3")
        try:
            rows.append([float(v) for v in parts[:3]])
        except ValueError:
            raise ScanError(f"scan {path}: line {n} is not numbers: {line[:40]!r}") from None
    return np.array(rows, float).reshape(-1, 3)


def _read_mesh(path: Path, max_points: int, seed: int) -> np.ndarray:
    import trimesh

    try:
        geom = trimesh.load(str(path), force=None, process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types on bad files
        raise ScanError(f"scan {path}: cannot read it ({type(exc).__name__}: "
                        f"{' '.join(str(exc).split())[:120]})") from None
    if isinstance(geom, trimesh.Scene):
        parts = list(geom.dump()) if geom.geometry else []
        if not parts:
            raise ScanError(f"scan {path}: the file holds no geometry")
        geom = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
    if isinstance(geom, trimesh.Trimesh) and len(geom.faces) > 0:
        if not np.all(np.isfinite(geom.vertices)):
            raise ScanError(f"scan {path}: a vertex is not a finite number")
        if geom.area <= 0.0:
            raise ScanError(f"scan {path}: the mesh has no area (degenerate faces)")
        # even sampling of the surface: a scan mesh is dense where the scanner
        # lingered, which would weight those areas in the fit
        rng = np.random.default_rng(seed)
        pts, _ = trimesh.sample.sample_surface(geom, max_points, seed=rng)
        return np.asarray(pts, float)
    vertices = getattr(geom, "vertices", None)
    if vertices is None:
        raise ScanError(f"scan {path}: neither a mesh nor a point cloud")
    return np.asarray(vertices, float).reshape(-1, 3)


def _check_points(pts: np.ndarray, where) -> np.ndarray:
    pts = np.asarray(pts, float).reshape(-1, 3)
    if len(pts) == 0:
        raise ScanError(f"scan {where}: empty (no points)")
    if not np.all(np.isfinite(pts)):
        raise ScanError(f"scan {where}: a coordinate is not a finite number")
    if len(pts) < 10:
        raise ScanError(f"scan {where}: {len(pts)} points, at least 10 are needed to align it")
    if float(np.ptp(pts, axis=0).max()) <= 0.0:
        raise ScanError(f"scan {where}: every point is the same point")
    return pts


def _thin(pts: np.ndarray, max_points: int, seed: int) -> np.ndarray:
    if len(pts) <= max_points:
        return pts
    rng = np.random.default_rng(seed)
    return pts[np.sort(rng.choice(len(pts), max_points, replace=False))]


# ---------------------------------------------------------------- geometry


def _lattice(tri: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on every triangle (T, 3, 3) no farther than ``spacing`` from any
    point of it (a barycentric lattice fine enough for its longest edge), and
    the triangle each belongs to."""
    edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    steps = np.clip(np.ceil(edges / spacing), 1, 256).astype(int)
    pts, owner = [], []
    for n in np.unique(steps):
        sel = np.flatnonzero(steps == n)
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u, v = i[keep] / n, j[keep] / n
        w = np.stack([1 - u - v, u, v], axis=1)  # (L, 3) barycentric weights
        pts.append(np.einsum("lk,tkd->tld", w, tri[sel]).reshape(-1, 3))
        owner.append(np.repeat(sel, len(w)))
    return np.concatenate(pts), np.concatenate(owner)


class TriangleSurface:
    """Triangles (T, 3, 3), mm, with exact point-to-surface distances.

    Candidate triangles come from a k-d tree of points sown on them at most
    ``spacing`` apart: a triangle none of whose points is among a query's k
    nearest is then at least (k-th distance - spacing) away, which proves
    the nearest candidate exact or asks for more."""

    def __init__(self, triangles: np.ndarray, spacing: float | None = None, k: int = 12):
        self.triangles = np.asarray(triangles, float)
        if spacing is None:
            size = float(np.ptp(self.triangles.reshape(-1, 3), axis=0).max())
            spacing = size / 100.0
        self.spacing = float(spacing)
        self._k = k
        self._lattice_tree = None
        self._centres = cKDTree(self.triangles.mean(axis=1))

    @property
    def _tree(self) -> cKDTree:
        # built on the first exact query: ICP's many approximate ones do without
        if self._lattice_tree is None:
            seeds, self._owner = _lattice(self.triangles, self.spacing)
            self._lattice_tree = cKDTree(seeds)
        return self._lattice_tree

    def closest(self, points: np.ndarray, exact: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Closest surface points (M, 3) and distances (M,), mm. ``exact=False``
        takes the nearest of the triangles with the 8 nearest centres, without
        proof: what ICP's correspondences need, at a fraction of the cost."""
        points = np.asarray(points, float)
        if not exact:
            k = min(8, len(self.triangles))
            _, idx = self._centres.query(points, k=k)
            idx = np.asarray(idx).reshape(len(points), -1)
            rows = np.repeat(np.arange(len(points)), idx.shape[1])
            return self._nearest_of(points, rows, idx.ravel())
        q, d, bound = self._closest_among(points, min(self._k, self._tree.n))
        todo = np.flatnonzero(d > bound)
        if len(todo):
            # the rest: every triangle with a seed within d + spacing is a
            # candidate, since the nearest point has a seed that close
            balls = self._tree.query_ball_point(points[todo], d[todo] + self.spacing)
            sizes = np.fromiter((len(b) for b in balls), int, len(balls))
            rows = np.repeat(np.arange(len(todo)), sizes)
            tri = self._owner[np.concatenate([np.asarray(b, int) for b in balls])]
            key = np.unique(rows * len(self.triangles) + tri)
            q[todo], d[todo] = self._nearest_of(points[todo], key // len(self.triangles),
                                                key % len(self.triangles))
        return q, d

    def _nearest_of(self, points: np.ndarray, rows: np.ndarray, tri: np.ndarray):
        """The nearest of the candidate pairs (rows into points, triangle)."""
        from trimesh.triangles import closest_point

        cand = closest_point(self.triangles[tri], points[rows])
        d2 = np.sum((cand - points[rows]) ** 2, axis=1)
        order = np.lexsort((d2, rows))
        rows_o = rows[order]
        pick = order[np.r_[True, rows_o[1:] != rows_o[:-1]]]
        return cand[pick], np.sqrt(d2[pick])

    def _closest_among(self, points: np.ndarray, k: int):
        """Nearest point on the triangles owning the k nearest seeds, its
        distance, and the distance below which it is proven the nearest."""
        dist, idx = self._tree.query(points, k=k)
        dist = np.asarray(dist, float).reshape(len(points), -1)
        tri = self._owner[np.asarray(idx).reshape(len(points), -1)]
        # a triangle usually owns several of the k seeds: measure each once
        tri.sort(axis=1)
        first = np.ones_like(tri, bool)
        first[:, 1:] = tri[:, 1:] != tri[:, :-1]
        rows, cols = np.nonzero(first)
        q, d = self._nearest_of(points, rows, tri[rows, cols])
        return q, d, dist[:, -1] - self.spacing


def _strip(points: np.ndarray, e2: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Triangles of one ribbon's mid-surface: the centroid +- width/2 along e2.
    Each element is cut across into cells about as wide as long, on its own
    (the cells need not meet those of the next element: only the union is
    measured), so that the nearest-centre search of TriangleSurface holds."""
    seg = np.maximum(np.linalg.norm(np.diff(points, axis=0), axis=1), 1e-12)
    tris = []
    for m in np.unique(np.clip(np.ceil(np.maximum(width[:-1], width[1:]) / seg), 1, 64)):
        sel = np.flatnonzero(np.clip(np.ceil(np.maximum(width[:-1], width[1:]) / seg), 1, 64)
                             == m)
        s = np.linspace(-0.5, 0.5, int(m) + 1)
        lo = points[sel, None, :] + s[None, :, None] * (width[sel, None, None] * e2[sel, None, :])
        hi = (points[sel + 1, None, :]
              + s[None, :, None] * (width[sel + 1, None, None] * e2[sel + 1, None, :]))
        a, b, c, d = lo[:, :-1], hi[:, :-1], hi[:, 1:], lo[:, 1:]
        tris.append(np.stack([a, b, c], axis=2).reshape(-1, 3, 3))
        tris.append(np.stack([a, c, d], axis=2).reshape(-1, 3, 3))
    return np.concatenate(tris)


def ribbon_triangles(solve_doc: dict) -> np.ndarray:
    """Triangles of every assembled ribbon of a solve document, mm."""
    tris = []
    for rib in solve_doc["ribbons"]:
        asm = rib["assembled"]
        pts = np.asarray(asm["points"], float)
        triads = np.asarray(asm["triads"], float)
        tris.append(_strip(pts, triads[:, :, 1], np.asarray(rib["width"], float)))
    return np.concatenate(tris)


def surface_triangles(surface, rings: int = 48) -> np.ndarray:
    """Triangles of the target surface, mm: rings from the centre O to the rim
    of D, each cut around into about square cells (so the innermost are not
    slivers), the angle counts doubling outwards so every ring's angles are
    among the rim's. Cells with an undefined corner are dropped."""
    finest = 8 * 2 ** int(np.ceil(np.log2(max(np.pi * rings / 4, 1))))
    angles = np.linspace(0.0, 2.0 * np.pi, finest + 1)
    rim = surface.rim_points(angles[:-1])
    rim = np.vstack([rim, rim[:1]])
    c = np.asarray(surface.domain.center, float)
    s = np.linspace(0.0, 1.0, rings + 1)
    tris = []
    for j in range(rings):
        count = 8
        while count < finest and count < 2 * np.pi * s[j + 1] * rings:
            count *= 2
        cols = rim[:: finest // count]
        yz0 = c + s[j] * (cols - c)
        yz1 = c + s[j + 1] * (cols - c)
        p0 = np.column_stack([surface.lift(yz0[:, 0], yz0[:, 1]), yz0])
        p1 = np.column_stack([surface.lift(yz1[:, 0], yz1[:, 1]), yz1])
        a, b, cc, d = p0[:-1], p1[:-1], p1[1:], p0[1:]
        tris.append(np.stack([a, b, cc], axis=1))
        tris.append(np.stack([a, cc, d], axis=1))
    tri = np.concatenate(tris)
    ok = np.all(np.isfinite(tri), axis=(1, 2))
    tri = tri[ok]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return tri[area > 0.0]


# ---------------------------------------------------------------- alignment


def kabsch(src: np.ndarray, dst: np.ndarray, w: np.ndarray | None = None):
    """Rotation R (3, 3) and translation t (3,) minimising sum w |R src + t - dst|^2
    (a proper rotation: det R = +1)."""
    w = np.ones(len(src)) if w is None else np.asarray(w, float)
    w = w / w.sum()
    cs, cd = w @ src, w @ dst
    H = (src - cs).T @ ((dst - cd) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0])
    R = Vt.T @ D @ U.T
    return R, cd - R @ cs


def _rodrigues(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    return np.eye(3) if angle == 0.0 else _rot_about(w / angle, angle)


def _plane_step(pts: np.ndarray, target: TriangleSurface, trim: float):
    """One Gauss-Newton step of the trimmed distance: the normal of each pair
    is the gradient of the distance (the face normal inside a strip, the
    direction to its edge beyond it), so sliding along a ribbon, which
    point-to-point ICP corrects only slowly through the edges, is solved in
    a step. Returns (dR, dt, trimmed RMS before the step, mm)."""
    q, d = target.closest(pts, exact=False)
    keep = d <= np.quantile(d, trim)
    p, q, d = pts[keep], q[keep], d[keep]
    n = (p - q) / np.maximum(d, 1e-300)[:, None]
    flat = d < 1e-12
    if np.any(flat):  # on the surface: no direction to it; these pairs add nothing
        n[flat] = 0.0
    A = np.hstack([np.cross(p, n), n])
    b = -np.einsum("ij,ij->i", n, p - q)
    x = np.linalg.lstsq(A.T @ A, A.T @ b, rcond=None)[0]
    dR = _rodrigues(x[:3])
    return dR, x[3:], float(np.sqrt(np.mean(d ** 2)))


def icp(points: np.ndarray, target: TriangleSurface, R0: np.ndarray, t0: np.ndarray,
        iterations: int = 30, trim: float = TRIM, tol: float = 1e-7):
    """Trimmed point-to-surface ICP (Gauss-Newton on the distance) from
    (R0, t0): (R, t, trimmed RMS in mm)."""
    R, t = np.asarray(R0, float), np.asarray(t0, float)
    scale = float(np.ptp(points, axis=0).max())
    last = np.inf
    for _ in range(iterations):
        dR, dt, rms = _plane_step(points @ R.T + t, target, trim)
        R, t = dR @ R, dR @ t + dt
        # trimming swaps pairs in and out, so the steps jitter at round-off
        # level long after the fit has stopped improving
        if rms > last * (1.0 - 1e-6):
            break
        last = rms
        # the step is a motion of the scan: stop when it moves no point by tol x size
        if np.linalg.norm(dR - np.eye(3)) * scale + np.linalg.norm(dt) < tol * scale:
            break
    _, d = target.closest(points @ R.T + t, exact=False)
    keep = d <= np.quantile(d, trim)
    return R, t, float(np.sqrt(np.mean(d[keep] ** 2)))


def _frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal axes (columns; the last the least spread, the substrate's
    normal for a dome-like part) and the centre of the bounding box."""
    c = points.mean(axis=0)
    _, vec = np.linalg.eigh(np.cov((points - c).T))
    axes = vec[:, ::-1]
    if np.linalg.det(axes) < 0:
        axes[:, 1] *= -1
    lo, hi = points.min(axis=0), points.max(axis=0)
    return axes, 0.5 * (lo + hi)


def _rot_about(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def initial_guesses(scan: np.ndarray, model: np.ndarray, turns: int = 12) -> list:
    """Rigid guesses (R, t) taking the scan onto the model: the scan as given,
    translated box centre to box centre; and its principal frame onto the
    model's (the least-spread axis is the substrate's normal, either way up),
    turned about that normal in ``turns`` steps."""
    _, bs = _frame(scan)
    _, bm = _frame(model)
    out = [(np.eye(3), bm - bs)]
    As, _ = _frame(scan)
    Am, _ = _frame(model)
    cs, cm = scan.mean(axis=0), model.mean(axis=0)
    for flip in (1.0, -1.0):
        Bs = As * np.array([flip, 1.0, flip])  # keeps det +1, the normal turned over
        base = Am @ Bs.T
        for k in range(turns):
            R = _rot_about(Am[:, 2], 2 * np.pi * k / turns) @ base
            out.append((R, cm - R @ cs))
    return out


@dataclass
class Alignment:
    """The rigid motion x -> R x + t (mm) taking the scan onto the design."""

    rotation: np.ndarray
    translation: np.ndarray
    residual: float  # trimmed RMS point-to-ribbon distance, mm
    candidates: int

    @property
    def angle(self) -> float:
        """Rotation angle of R, radians."""
        return float(np.arccos(np.clip((np.trace(self.rotation) - 1) / 2, -1.0, 1.0)))

    def to_dict(self) -> dict:
        return {"rotation": self.rotation.tolist(), "translation": self.translation.tolist(),
                "angle": self.angle, "residual": self.residual,
                "trim": TRIM, "candidates": self.candidates}


def align(scan: np.ndarray, ribbons: TriangleSurface, model_points: np.ndarray,
          seed: int = 0, coarse_points: int = 800) -> Alignment:
    """Align the scan (M, 3) to the ribbons: every initial guess is refined
    briefly on a subsample, the best few fully. Among guesses that fit
    equally well (a symmetric design) the smallest rotation wins, so a scan
    already near the design's frame keeps its own orientation."""
    rng = np.random.default_rng(seed)
    sub = scan if len(scan) <= coarse_points else scan[
        rng.choice(len(scan), coarse_points, replace=False)]
    trials = []
    for R0, t0 in initial_guesses(scan, model_points):
        R, t, rms = icp(sub, ribbons, R0, t0, iterations=8)
        trials.append((rms, R, t))
    # the scan as given (the first guess) is always refined: a scan taken in
    # the design's frame must not be turned onto a symmetric copy of itself
    ranked = [trials[0], *sorted(trials[1:], key=lambda x: x[0])[:2]]
    best = [icp(scan, ribbons, R0, t0) for _, R0, t0 in ranked]
    lowest = min(b[2] for b in best)
    size = float(np.ptp(model_points, axis=0).max())
    tied = [b for b in best if b[2] <= 1.05 * lowest + 1e-4 * size]
    R, t, rms = min(tied, key=lambda b: np.trace(b[0]) * -1.0)
    return Alignment(R, t, rms, len(trials))


# ---------------------------------------------------------------- the design


def check_solve_document(doc, where: str = "design") -> dict:
    """``doc`` if it is a solve document whose ribbons carry what the
    comparison reads (assembled points and triads, width, target points, the
    centre); ScanError naming the first missing or malformed field otherwise."""
    if not isinstance(doc, dict) or doc.get("format") != "buckle-studio-solve":
        fmt = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ScanError(f"{where}: format {fmt!r} is not a solve document (buckle-studio-solve)")
    ribbons = doc.get("ribbons")
    if not isinstance(ribbons, list) or not ribbons:
        raise ScanError(f"{where}: ribbons must be a non-empty list")
    try:
        center = np.asarray(doc.get("center"), float)
    except (TypeError, ValueError):
        center = np.zeros(0)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise ScanError(f"{where}: center must be 3 finite numbers")
    for k, rib in enumerate(ribbons):
        fields = {"assembled.points": (-1, 3), "assembled.triads": (-1, 3, 3),
                  "target.points": (-1, 3), "width": (-1,)}
        n = None
        for name, shape in fields.items():
            value = rib
            for part in name.split("."):
                value = value.get(part) if isinstance(value, dict) else None
            try:
                arr = np.asarray(value, float)
            except (TypeError, ValueError):
                arr = np.zeros((0,))
            ok = arr.ndim == len(shape) and arr.shape[1:] == shape[1:] and len(arr) >= 2
            if not ok or not np.all(np.isfinite(arr)):
                raise ScanError(f"{where}: ribbons[{k}].{name} must be an array of finite "
                                f"numbers of shape (N+1{''.join(f', {d}' for d in shape[1:])})")
            if n is not None and len(arr) != n:
                raise ScanError(f"{where}: ribbons[{k}].{name} has {len(arr)} nodes, "
                                f"assembled.points {n}")
            n = len(arr)
    return doc


def solved_design(source: str):
    """(solve document, target Surface) of ``source``: a ``studio solve --json``
    file is read as it is; a project file or a preset name is solved first.
    DesignError / SimulationError / ScanError with one line on bad input."""
    import os

    from studio.assembly.report import SOLVE_FORMAT, solve_document
    from studio.assembly.simulate import simulate
    from studio.design.document import DesignDocument, load_source
    from studio.design.errors import DesignError
    from studio.design.fileio import FileError, read_json
    from studio.design.surfaces import resolve_surface

    data = None
    if source.lower().endswith(".json") or os.sep in source:
        try:
            data = read_json(source, "design")
        except FileError as exc:
            raise ScanError(str(exc)) from None
    if isinstance(data, dict) and data.get("format") == SOLVE_FORMAT:
        doc = check_solve_document(data, f"design {source}")
        return doc, resolve_surface(doc["surface"]) if "surface" in doc else None
    if data is not None:
        try:
            design = DesignDocument.from_dict(data)
        except DesignError as exc:
            raise ScanError(f"design {source}: neither a solve document nor a project file "
                            f"({exc})") from None
    else:
        design = load_source(source)
    surface = resolve_surface(design.design.surface)
    sim = simulate(design, surface=surface)
    return solve_document(design, sim, surface), surface


# ---------------------------------------------------------------- figures


def _stats(d: np.ndarray) -> dict:
    return {"rms": float(np.sqrt(np.mean(d ** 2))), "p95": float(np.percentile(d, 95)),
            "max": float(np.max(d)), "mean": float(np.mean(d))}


@dataclass
class Comparison:
    """A scan against a solved design: alignment, distances (mm) and delta_C."""

    alignment: Alignment
    points: np.ndarray  # the scan's points, aligned (M, 3), mm
    to_design: np.ndarray  # distance of each to the ribbons, mm
    to_target: np.ndarray | None  # to the target surface, mm
    delta_C: float  # eq. 9 from the scan, mean over the ribbons (eq. 21)
    delta_C_model: float | None  # the solved model's, for reference
    coverage: float  # fraction of centroid nodes with a scan point near them
    per_ribbon: list = field(default_factory=list)

    def to_dict(self) -> dict:
        def nan_none(v):
            return None if v is None or not np.isfinite(v) else float(v)

        return {
            "alignment": self.alignment.to_dict(),
            "points": len(self.points),
            "distance_to_design": _stats(self.to_design),
            "distance_to_target": None if self.to_target is None else _stats(self.to_target),
            "delta_C": nan_none(self.delta_C),
            "delta_C_model": nan_none(self.delta_C_model),
            "centroid_coverage": self.coverage,
            "ribbons": self.per_ribbon,
        }


#: scan points a centroid node needs within half the width to be measured
MIN_NEAR = 6


def _height_at_node(off: np.ndarray, triad: np.ndarray) -> float:
    """Height (mm, along e1) of the scanned surface above a centroid node:
    a quadric h(u, v) fitted to the nearby points in the section frame
    (u along e2, v along e3) taken at u = v = 0. A plain mean of the points
    would sit the ball's sagitta (r^2 / 4R, a quarter of a mm on the
    hemisphere) inside a curved part."""
    h = off @ triad[:, 0]
    u, v = off @ triad[:, 1], off @ triad[:, 2]
    A = np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])
    coef, *_ = np.linalg.lstsq(A, h, rcond=None)
    return float(coef[0])


def _scan_delta_C(solve_doc: dict, tree: cKDTree) -> tuple[float, float, list]:
    """delta_C (eq. 9) with the built centroid taken from the scan: at each
    assembled centroid node, the scanned surface's point along the section
    normal e1, from the scan points within half the ribbon's width (the
    points nearest the centroid). Where along the ribbon a node lies is its
    arc length, as eq. 9 compares, so only the offset off the ribbon counts.
    A single nearest point would carry the sampling spacing into delta_C.
    Nodes with fewer than MIN_NEAR points near (a partial scan) are left
    out; the mean over the ribbons is eq. 21's."""
    center = np.asarray(solve_doc["center"], float)
    per, covered, total = [], 0, 0
    for rib in solve_doc["ribbons"]:
        model = np.asarray(rib["assembled"]["points"], float)
        triads = np.asarray(rib["assembled"]["triads"], float)
        radius = np.maximum(0.5 * np.asarray(rib["width"], float), 1e-9)
        target = np.asarray(rib["target"]["points"], float)
        built = np.full_like(model, np.nan)
        for i, near in enumerate(tree.query_ball_point(model, radius)):
            if len(near) >= MIN_NEAR:
                built[i] = model[i] + triads[i][:, 0] * _height_at_node(
                    tree.data[near] - model[i], triads[i])
        ok = np.all(np.isfinite(built), axis=1)
        covered += int(ok.sum())
        total += len(ok)
        entry = {"index": int(rib["index"]), "nodes_covered": int(ok.sum()),
                 "nodes": len(ok), "delta_C": None}
        den = np.linalg.norm(target[ok] - center)
        if ok.sum() >= 2 and den > 0:
            entry["delta_C"] = float(np.linalg.norm(built[ok] - target[ok]) / den)
        per.append(entry)
    vals = [p["delta_C"] for p in per if p["delta_C"] is not None]
    return (float(np.mean(vals)) if vals else float("nan")), covered / max(total, 1), per


def compare(scan: np.ndarray, solve_doc: dict, surface=None, seed: int = 0) -> Comparison:
    """Align a scan (M, 3, mm) to a solve document's assembled ribbons and
    measure it; ``surface`` (the target Surface) adds the distances to it.
    Refuses (ScanError) a scan that does not overlap the design."""
    scan = _check_points(scan, "points")
    check_solve_document(solve_doc)
    ribbons = TriangleSurface(ribbon_triangles(solve_doc))
    model_cloud = ribbons.triangles.reshape(-1, 3)
    size = float(np.ptp(model_cloud, axis=0).max())
    al = align(scan, ribbons, model_cloud, seed=seed)
    moved = scan @ al.rotation.T + al.translation
    _, d_design = ribbons.closest(moved)
    gate = OVERLAP_GATE * size
    near = float(np.mean(d_design <= gate))
    if near < MIN_OVERLAP:
        raise ScanError(f"scan does not overlap the design: after the best alignment only "
                        f"{100 * near:.0f} % of its points lie within {gate:.3g} mm of the "
                        f"ribbons (at least {100 * MIN_OVERLAP:.0f} % are needed)")
    # and the design must meet the scan: a scan in inches read as mm fits
    # snugly on a corner of the part but covers none of it
    tree = cKDTree(moved)
    nodes = np.concatenate([np.asarray(r["assembled"]["points"], float)
                            for r in solve_doc["ribbons"]])
    seen = float(np.mean(np.isfinite(tree.query(nodes, distance_upper_bound=gate)[0])))
    if seen < MIN_SEEN:
        raise ScanError(f"scan does not overlap the design: after the best alignment it comes "
                        f"within {gate:.3g} mm of only {100 * seen:.0f} % of the ribbons' "
                        f"centroid nodes (at least {100 * MIN_SEEN:.0f} % are needed; is the "
                        "scan in mm?)")
    d_target = None
    if surface is not None:
        _, d_target = TriangleSurface(surface_triangles(surface)).closest(moved)
    dC, coverage, per = _scan_delta_C(solve_doc, tree)
    model_dC = (solve_doc.get("errors") or {}).get("delta_C")
    return Comparison(al, moved, d_design, d_target, dC, model_dC, coverage, per)
