"""Build a general caged framework (Sec. 2.5.2): every ribbon's target,
precursor and end loads, all joined rigidly at O.

Readings (docs/strategies.md says why):
- Eq. 19 takes the centroid as the mean of the two cutting lines at the same
  parameter. We interpolate both lines and the centroid with the same
  chord-length knots (those of the centroid's points), so the centroid's
  projection is exactly the mean at every parameter, except at the two
  ends: the mean of two boundary points lies inside D, where a ribbon would
  end in mid-air, so the centroid's ends are the boundary points on the
  mean ray of the two cutting lines' ends.
- Eq. 20 measures the width in the projection, as printed: |p1(u) - p2(u)|
  in the YZ plane. That is the distance the laser cuts between the two lines
  drawn on the platform's plan, it needs no lift of the cutting lines (which
  may leave the surface's graph near a vertical rim), and on a surface of
  revolution it is the chord 2 rho sin(pi/2n) of eq. 8's arc pi rho / n
  (0.3 % narrower at n = 8). The width is held at its value at S_O - a Ls
  over |S - S_O| < a Ls, S_O the arc length at O (eq. 20 with Ls/2 -> S_O).
- The flat ribbons meet at O with the target's angles between their
  tangents there, measured in the tangent plane at O (mapped onto the
  platform by the rotation that takes the normal at O to X); the joint is
  rigid (the paper assumes the angle phi unchanged), so one in-plane
  orientation beta turns the whole precursor (studio.design.loads).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import fields, replace

import numpy as np
from scipy.interpolate import make_interp_spline

from studio.design.caged import CagedDesign, cuts_of, detect_mirrors
from studio.design.central import slenderness_problem, thickness_of
from studio.design.centroid import MappedLine, integrate_centroid, projection_path
from studio.design.errors import DesignError
from studio.design.loads import end_loads_at, framework_beta, rotate, wrap_angle
from studio.design.precursor import OUTLINE_PER_ELEMENT, build_precursor, flat_state
from studio.design.ribbons import Ribbon, below_platform, outline_fold
from studio.design.strategy import Copy, FrameworkBuild, Joint
from studio.design.surfaces import _memo, resolve_surface, rim_points
from studio.design.target import target_ribbon
from studio.design.validity import _inside, _segments_cross, path_problems, proper_crossings
from studio.design.width import normalised_width
from studio.geometry.surface import SurfaceError

#: samples of each half cutting line (O to an end) for the crossing checks
HALF_SAMPLES = 16
#: samples of a whole cutting line for the inside-D and self-crossing checks
LINE_SAMPLES = 48


class CutLines:
    """The projection of one ribbon of a framework: its two cutting lines
    through their sample points (mm) and its centroid, their mean (eq. 19)
    with its ends at ``ends`` (on the boundary of D); the caged and the
    sliced layouts both."""

    def __init__(self, index: int, lines, ends: np.ndarray):
        self.index = index
        self.lines = [np.asarray(ln, dtype=float) for ln in lines]
        mid = 0.5 * (self.lines[0] + self.lines[1])
        mid[0], mid[-1] = ends[0], ends[1]
        self.points = mid
        self.path = projection_path(mid)
        self.knots = self.path.knots
        self.splines = [make_interp_spline(self.knots, ln, k=3) for ln in self.lines]

    def width(self, u) -> np.ndarray:
        """Distance (mm) between the two cutting lines at path parameters u (eq. 20)."""
        u = np.asarray(u, dtype=float)
        return np.hypot(*(self.splines[0](u) - self.splines[1](u)).T)


class Layout(CutLines):
    """The projection of one caged ribbon: its cutting lines through A, B, O,
    C, D and its centroid (mm)."""

    def __init__(self, index: int, cuts: np.ndarray, center: np.ndarray, ends: np.ndarray):
        c = np.asarray(center, dtype=float)
        self.center = c
        super().__init__(index, [np.vstack([cuts[k, :2], c, cuts[k, 2:]]) for k in range(2)],
                         ends)

    def half_lines(self, joint_radius: float) -> list[np.ndarray]:
        """The four half cutting lines (O to an end, in that order) sampled
        outside the joint's radius; the parts inside are cut as one."""
        uO = self.knots[2]
        out = []
        for spl in self.splines:
            for u_end in (self.knots[0], self.knots[-1]):
                p = spl(np.linspace(uO, u_end, HALF_SAMPLES + 1))
                keep = np.hypot(*(p - self.center).T) >= joint_radius
                out.append(p[keep])
        return out


def _crossings(halves: list[np.ndarray], owners: list[tuple[int, int, int]],
               center) -> str | None:
    """Why two half cutting lines cross (naming ribbons and lines), or None.

    Only segments of half lines whose angular ranges seen from O overlap are
    tested: a crossing point lies in both ranges (a segment off O sweeps the
    short arc between its ends), and neighbouring halves are the only ones
    that overlap, so this tests ~1/10 of all pairs, in the same order."""
    segs, who, arcs = [], [], []
    c = np.asarray(center, dtype=float)
    for k, h in enumerate(halves):
        if len(h) >= 2:
            segs.append(np.stack([h[:-1], h[1:]], axis=1))
            who.append(np.full(len(h) - 1, k))
            t = np.unwrap(np.arctan2(h[:, 1] - c[1], h[:, 0] - c[0]))
            arcs.append((float(t.min()), float(t.max())))
    if len(segs) < 2:
        return None
    s = np.concatenate(segs)
    w = np.concatenate(who)
    lo, hi = np.array(arcs).T
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    near = np.abs(wrap_angle(mid[:, None] - mid[None, :])) <= half[:, None] + half[None, :] + 1e-9
    start = np.concatenate([[0], np.cumsum([len(g) for g in segs])])
    pi, pj = [], []
    for k1, k2 in zip(*np.nonzero(np.triu(near, k=1)), strict=True):
        a = np.arange(start[k1], start[k1 + 1])
        b = np.arange(start[k2], start[k2 + 1])
        pi.append(np.repeat(a, len(b)))
        pj.append(np.tile(b, len(a)))
    if not pi:
        return None
    i, j = np.concatenate(pi), np.concatenate(pj)
    order = np.lexsort((j, i))  # the order of np.triu_indices: the same first crossing
    i, j = i[order], j[order]
    a, b, c, d = s[i, 0], s[i, 1], s[j, 0], s[j, 1]
    scale = float(np.max(np.hypot(*(s[:, 1] - s[:, 0]).T))) ** 2
    hit = proper_crossings(a, b, c, d, 1e-9 * scale)
    if not hit.any():
        return None
    k = int(np.flatnonzero(hit)[0])
    (r1, l1, _), (r2, l2, _) = owners[w[i[k]]], owners[w[j[k]]]
    where = 0.5 * (a[k] + b[k])
    what = ("its cutting lines 1 and 2 cross" if r1 == r2 and l1 != l2 else
            f"cutting line {l1 + 1} crosses cutting line {l2 + 1} of ribbon {r2 + 1}"
            if r1 != r2 else f"cutting line {l1 + 1} crosses itself")
    return (f"ribbon {r1 + 1}: {what} near ({where[0]:.3g}, {where[1]:.3g}) mm (ribbons "
            "must not overlap: move the sample points apart)")


def _order_problem(cuts: np.ndarray, center) -> str | None:
    """Why two ribbons' arms overlap on the boundary (the arc between one
    arm's two ends reaches into another's), or None. Arms may touch: the
    straight default tiles D."""
    ang = np.arctan2(*(cuts[:, :, [0, 3]] - np.asarray(center)).transpose(3, 0, 1, 2)[::-1])
    # arm (ribbon r, end e): its lines' ends ang[r, 0, e], ang[r, 1, e]
    a1, a2 = ang[:, 0, :].ravel(), ang[:, 1, :].ravel()
    half = 0.5 * np.abs(wrap_angle(a1 - a2))
    mid = a2 + 0.5 * wrap_angle(a1 - a2)
    gap = np.abs(wrap_angle(mid[:, None] - mid[None, :]))
    over = gap < half[:, None] + half[None, :] - 1e-9
    np.fill_diagonal(over, False)
    if not over.any():
        return None
    i, j = (int(v) for v in np.argwhere(over)[0])
    arm = "AD"
    return (f"ribbon {i // 2 + 1}: its {arm[i % 2]} arm overlaps the {arm[j % 2]} arm of "
            f"ribbon {j // 2 + 1} on the boundary of D (ribbons must not overlap: move "
            "their end points apart)")


#: checked ribbon layouts kept per surface (a drag changes one or two ribbons)
LAYOUT_CACHE = 64
# the studio builds on worker threads while the GUI thread may build too
_CACHE_LOCK = threading.Lock()


def _cached(cache: OrderedDict, key):
    """The cached value of ``key`` (made most recent), or None."""
    with _CACHE_LOCK:
        value = cache.get(key)
        if value is not None:
            cache.move_to_end(key)
        return value


def _keep(cache: OrderedDict, key, value, limit: int) -> None:
    """Cache ``value`` under ``key``, dropping the least recent beyond ``limit``."""
    with _CACHE_LOCK:
        cache[key] = value
        while len(cache) > limit:
            cache.popitem(last=False)


def _layout_entries(surface, cuts: np.ndarray, c: np.ndarray, ends: np.ndarray) -> list[dict]:
    """Per ribbon: its Layout (None if it has none) and its own problems
    ("outside": sample points outside D or no path, "lines": its cutting
    lines leaving D or crossing themselves, "path": its centroid's), each
    ribbon checked once per surface for its cutting lines and ends (the
    checks depend on nothing else); the new ones in one query of D."""
    cache = _memo(surface).setdefault("caged_layouts", OrderedDict())
    keys = [(i, cuts[i].tobytes(), ends[i].tobytes()) for i in range(len(cuts))]
    entries = [_cached(cache, k) for k in keys]
    todo = [i for i, e in enumerate(entries) if e is None]
    if todo:
        inside_all = _inside(surface, cuts[todo][:, :, 1:3].reshape(-1, 2)).reshape(len(todo), 4)
        names = ["B1", "C1", "B2", "C2"]
        new = []
        for row, i in enumerate(todo):
            inner = cuts[i, :, 1:3].reshape(-1, 2)
            e = {"outside": [f"ribbon {i + 1}: sample point {names[k]} ({inner[k, 0]:.4g}, "
                             f"{inner[k, 1]:.4g}) lies outside D"
                             for k in range(4) if not inside_all[row, k]],
                 "layout": None, "lines": [], "path": []}
            if not e["outside"]:
                try:
                    e["layout"] = Layout(i, cuts[i], c, ends[i])
                except DesignError as exc:
                    e["outside"].append(f"ribbon {i + 1}: {exc}")
            entries[i] = e
            new.append(e)
        # every new cutting line sampled once, tested inside D in one query
        dense = [(e, k, spl(np.linspace(e["layout"].knots[0], e["layout"].knots[-1],
                                        LINE_SAMPLES + 1)))
                 for e in new if e["layout"] is not None
                 for k, spl in enumerate(e["layout"].splines)]
        if dense:
            pts = np.concatenate([p[1:-1] for _, _, p in dense])
            ok = _inside(surface, pts).reshape(len(dense), LINE_SAMPLES - 1)
            for (e, k, p), good in zip(dense, ok, strict=True):
                i = e["layout"].index
                if not good.all():
                    e["lines"].append(f"ribbon {i + 1}: cutting line {k + 1} leaves D between "
                                      "its sample points")
                elif _segments_cross(p):
                    e["lines"].append(f"ribbon {i + 1}: cutting line {k + 1} crosses itself")
        for e in new:
            lay = e["layout"]
            if lay is not None:
                e["path"] = [f"ribbon {lay.index + 1}: {p}"
                             for p in path_problems(surface, lay.path)]
        for i in todo:
            _keep(cache, keys[i], entries[i], LAYOUT_CACHE)
    return entries


def check_layout(design: CagedDesign, surface) -> tuple[list[str], list[Layout]]:
    """Every reason the cutting lines make no framework, and the layouts.

    The last answer is kept per surface (it depends only on the cutting lines
    and central_fraction): a drag update asks twice, for the build and for
    the drawing of the cutting lines (~15 ms each on 8 ribbons)."""
    problems = below_platform(surface)
    if problems:
        return [problems], []
    cuts = cuts_of(design, surface)
    key = (cuts.tobytes(), float(design.central_fraction))
    memo = _memo(surface)
    last = memo.get("caged_check")
    if last is not None and last[0] == key:
        return list(last[1]), list(last[2])
    out, layouts = _check_layout(design, surface, cuts)
    memo["caged_check"] = (key, tuple(out), tuple(layouts))
    return list(out), list(layouts)


def _check_layout(design: CagedDesign, surface, cuts: np.ndarray) -> tuple[list[str], list[Layout]]:
    c = np.asarray(surface.domain.center, dtype=float)
    out: list[str] = []
    layouts: list[Layout] = []
    # the centroids end on the boundary at the mean ray of their lines' ends
    ang = np.arctan2(*(cuts[:, :, [0, 3]] - c).transpose(3, 0, 1, 2)[::-1])
    mean = np.arctan2(np.sin(ang[:, 0]) + np.sin(ang[:, 1]), np.cos(ang[:, 0]) + np.cos(ang[:, 1]))
    ends = rim_points(surface, mean.ravel()).reshape(design.n_ribbons, 2, 2)
    entries = _layout_entries(surface, cuts, c, ends)
    for e in entries:
        out += e["outside"]
        if e["layout"] is not None:
            layouts.append(e["layout"])
    for e in entries:
        out += e["lines"]
    for e in entries:
        out += e["path"]
    if out:
        return out, layouts
    order = _order_problem(cuts, c)
    if order:
        return [order], layouts
    radius = design.central_fraction * float(np.mean([lay.path.length for lay in layouts]))
    halves, owners = [], []
    for lay in layouts:
        for k, h in enumerate(lay.half_lines(radius)):
            halves.append(h)
            owners.append((lay.index, k // 2, k % 2))
    cross = _crossings(halves, owners, c)
    return ([cross] if cross else []), layouts


#: integrated centroid lines kept per surface: a drag moves one handle and its
#: mirror partners, so most ribbons of the next design have the same centroid
LINE_CACHE = 64
#: how close (relative to D's size) a projection must be to a mirror image of
#: another for its centroid to be that line's image rather than integrated:
#: the sample points of a symmetric layout agree to rounding (~1e-15)
MIRROR_MATCH = 1e-11
#: how exactly (relative) a surface must be mirror-symmetric for mirrored lines
#: to be reused: the detection's 1e-7 would let an image differ from an
#: integration by more than the integrator's own error
MIRROR_EXACT = 1e-11


def _exact_mirrors(surface) -> tuple[tuple[float, float], ...]:
    """The projection maps diag(a_y, a_z) (mirrors through O and their
    product) under which the surface, its domain and its normal field are
    symmetric to MIRROR_EXACT, memoised per surface."""
    memo = _memo(surface)
    if "exact_mirrors" not in memo:
        memo["exact_mirrors"] = _find_exact_mirrors(surface)
    return memo["exact_mirrors"]


def _find_exact_mirrors(surface) -> tuple[tuple[float, float], ...]:
    c = np.asarray(surface.domain.center, dtype=float)
    angles = np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False) + 0.1234
    rim = rim_points(surface, angles) - c
    radius = np.hypot(*rim.T)
    scale = float(radius.max())
    frac = np.array([0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 0.97])
    rel = (frac[:, None, None] * rim[None, :, :]).reshape(-1, 2)
    candidates = []
    for m in detect_mirrors(surface):
        candidates.append((-1.0, 1.0) if m == "y" else (1.0, -1.0))
    if len(candidates) == 2:
        candidates.append((-1.0, -1.0))
    x0 = np.asarray(surface.lift(c[0] + rel[:, 0], c[1] + rel[:, 1]), dtype=float)
    ok = np.isfinite(x0)
    if not ok.any():
        return ()
    height = float(np.max(np.abs(x0[ok])))
    size = max(scale, height)
    n0 = np.asarray(surface.normal(np.column_stack([x0, c + rel])[ok]), dtype=float)
    out = []
    for a in candidates:
        A = np.array(a)
        ang = np.arctan2(A[1] * rim[:, 1], A[0] * rim[:, 0])
        rim_m = rim_points(surface, ang) - c
        if np.max(np.abs(np.hypot(*rim_m.T) - radius)) > MIRROR_EXACT * scale:
            continue
        q = c + rel * A
        x1 = np.asarray(surface.lift(q[:, 0], q[:, 1]), dtype=float)
        if not np.array_equal(np.isfinite(x1), ok):
            continue
        if np.max(np.abs(x1[ok] - x0[ok])) > MIRROR_EXACT * size:
            continue
        n1 = np.asarray(surface.normal(np.column_stack([x1, q])[ok]), dtype=float)
        if np.max(np.abs(n1 - n0 * np.array([1.0, *a]))) > MIRROR_EXACT:
            continue
        out.append(a)
    return tuple(out)


def _image_of(lay: Layout, other: Layout, maps, tol: float):
    """(map, reversed) such that ``lay``'s projection points are ``other``'s
    under the map (in reverse order if reversed), or None."""
    rel = other.points - other.center
    for a in maps:
        q = other.center + rel * np.array(a)
        if np.max(np.abs(lay.points - q)) <= tol:
            if lay is other:
                continue  # the line is its own image point by point: nothing to reuse
            return a, False
        if np.max(np.abs(lay.points - q[::-1])) <= tol:
            return a, True
    return None


def _centroids(surface, layouts: list[Layout], rtol: float) -> list:
    """The centroid line of every layout, each integrated once: from the
    per-surface cache when the same projection was integrated before (the
    line depends on nothing else), as the exact image of another ribbon's
    line where the surface and the two projections are mirror images, on
    one half only where a ribbon is its own reversed mirror image.

    Raises DesignError naming the ribbon whose line cannot be integrated."""
    memo = _memo(surface)
    cache = memo.setdefault("caged_lines", OrderedDict())
    maps = _exact_mirrors(surface)
    size = float(np.max(np.abs(surface.domain.boundary - surface.domain.center)))
    tol = MIRROR_MATCH * size
    lines: list = []
    for k, lay in enumerate(layouts):
        key = (lay.points.tobytes(), float(rtol))
        line = _cached(cache, key)
        if line is not None:
            lines.append(line)
            continue
        for i in range(k):
            rel = _image_of(lay, layouts[i], maps, tol)
            if rel is not None:
                line = MappedLine(lines[i], lay.path, 2, *rel)
                break
        if line is None:
            own = _image_of(lay, lay, maps, tol)
            half = own[0] if own is not None and own[1] else None
            try:
                line = integrate_centroid(surface, lay.path, start_knot=2, rtol=rtol,
                                          symmetric=half is not None,
                                          half_map=half if half is not None else (-1.0, -1.0))
            except DesignError as exc:
                raise DesignError(f"ribbon {lay.index + 1}: {exc}") from None
        _keep(cache, key, line, LINE_CACHE)
        lines.append(line)
    return lines


def _mesh(line, elements: int, every: int) -> tuple[np.ndarray, int]:
    """Fine arc lengths (mm) whose every ``every``-th sample is a node, with O
    a node: the elements split between the arms by their lengths."""
    Ls, S_O = line.length, line.start_S
    n_back = int(min(max(2, round(elements * S_O / Ls)), elements - 2))
    S_nodes = np.concatenate([np.linspace(0.0, S_O, n_back + 1),
                              np.linspace(S_O, Ls, elements - n_back + 1)[1:]])
    t = np.linspace(0.0, 1.0, every + 1)[:-1]
    fine = (S_nodes[:-1, None] + np.diff(S_nodes)[:, None] * t[None, :]).ravel()
    return np.append(fine, Ls), n_back


def _arm_width(S, S_O: float, Ls: float, widths) -> np.ndarray:
    """w-bar of eq. 16 on a ribbon whose joint sits at S_O: each arm is mapped
    onto its half of (w1, w2, 1, w2, w1) (dimensionless)."""
    S = np.asarray(S, dtype=float)
    s = np.where(S <= S_O, 0.5 * Ls * S / S_O, 0.5 * Ls * (1.0 + (S - S_O) / (Ls - S_O)))
    return normalised_width(s, Ls, widths)


def _psi_at_joint(target, node: int) -> float:
    """Flat tangent angle at O (rad from +Y) that keeps the target's angle
    between ribbons: the tangent turned with the tangent plane onto X = 0."""
    n = target.e1[node]
    s = 1.0 if n[0] >= 0.0 else -1.0
    # the shortest rotation taking n to s X (as Rotation.align_vectors gives
    # for one pair): about n x s X by the angle between them
    v = np.array([0.0, s * n[2], -s * n[1]])
    sv = float(np.linalg.norm(v))
    t = target.e3[node]
    if sv > 0.0:
        t = rotate(v / sv, math.atan2(sv, s * float(n[0])), t)
    return math.atan2(float(t[2]), float(t[1]))


#: the caged build's integration tolerance: 1e-9 keeps every ribbon's Ls to
#: ~1e-9 relative (against RTOL's 1e-11) and takes 0.63x its time, which for
#: 8 ribbons is ~0.7 s of each design's ~2 s (the FE mesh's error is ~1e-4)
CAGED_RTOL = 1e-9


def _ribbon_part(lay: Layout, line, elements: int, n: int, a: float, c: np.ndarray) -> tuple:
    """One ribbon's target, fine states and flat centroid in the framework's
    reference orientation (raises DesignError if its outline folds)."""
    every = OUTLINE_PER_ELEMENT
    S_fine, n_back = _mesh(line, elements, every)
    states = line.state(S_fine)
    nodes = slice(None, None, every)
    # eq. 8's hold radius is not asked for: the layout's width replaces the
    # target's below (it cost a dense evaluation of the line per ribbon)
    target = target_ribbon(line, S_fine[nodes], states[nodes], n, a, rho_hold=0.0)
    Ls, S_O = line.length, line.start_S
    u = states[:, 0]
    w_fine = lay.width(u)
    hold = float(lay.width(line.state([max(S_O - a * Ls, 0.0)])[:, 0])[0])
    w_fine = np.where(np.abs(S_fine - S_O) < a * Ls, hold, w_fine)
    target = _with_width(target, w_fine[nodes])
    fold = outline_fold(S_fine, states[:, 2], w_fine)
    if fold:
        raise DesignError(f"ribbon {lay.index + 1}: {fold}")
    dpsi = float(wrap_angle(_psi_at_joint(target, n_back) - states[n_back * every, 2]))
    flat_ref, psi_ref = flat_state(states[[0, -1]], c, dpsi)
    return (lay, line, S_fine, states, target, w_fine, n_back, dpsi, flat_ref, psi_ref)


def _copied(part: tuple) -> tuple:
    """A cached ribbon part with its arrays copied: each build owns what it returns."""
    lay, line, S_fine, states, target, w_fine, n_back, dpsi, flat_ref, psi_ref = part
    arrays = {f.name: getattr(target, f.name).copy() for f in fields(target)
              if isinstance(getattr(target, f.name), np.ndarray)}
    return (lay, line, S_fine.copy(), states.copy(), replace(target, **arrays), w_fine.copy(),
            n_back, dpsi, flat_ref.copy(), np.array(psi_ref, copy=True))


def build_caged(design: CagedDesign, surface=None, rtol: float = CAGED_RTOL) -> FrameworkBuild:
    """The framework of a caged design (surface resolved from the design if None).

    Raises DesignError naming the ribbon and the reason for an invalid layout.
    """
    if surface is None:
        surface = resolve_surface(design.surface)
    try:
        problems, layouts = check_layout(design, surface)
    except SurfaceError as exc:
        raise DesignError(str(exc)) from None
    if problems:
        raise DesignError("; ".join(problems))
    c = np.asarray(surface.domain.center, dtype=float)
    n, a = design.n_ribbons, design.central_fraction
    every = OUTLINE_PER_ELEMENT
    lines = _centroids(surface, layouts, rtol)
    Ls_mean = float(np.mean([ln.length for ln in lines]))
    thickness = thickness_of(design.thickness, Ls_mean)
    slender = slenderness_problem(thickness, min(ln.length for ln in lines))
    if slender:
        raise DesignError(slender)
    cache = _memo(surface).setdefault("caged_parts", OrderedDict())
    parts = []
    for lay, line in zip(layouts, lines, strict=True):
        # the ribbon's target and flat centroid depend on its layout (whose
        # line is integrated to rtol), the mesh, n and a, not on the others
        key = (lay, float(rtol), design.elements, n, float(a))
        part = _cached(cache, key)
        if part is None:
            part = _ribbon_part(lay, line, design.elements, n, a, c)
            _keep(cache, key, part, LINE_CACHE)
        parts.append(_copied(part))
    beta = framework_beta([(p[4], p[9], p[8]) for p in parts], c, design.release)
    ribbons = []
    for lay, line, S_fine, states, target, w_fine, _, dpsi, _, _ in parts:
        flat0, psi0 = flat_state(states[[0, -1]], c, 0.0)
        b = beta + dpsi
        ends = end_loads_at(target, psi0, flat0, c, b, design.wedge)
        widths = None if design.widths is None else design.widths[lay.index]
        w = w_fine * _arm_width(S_fine, line.start_S, line.length, widths)
        precursor = build_precursor(S_fine, states, c, every, w, thickness, b)
        ribbons.append(Ribbon(index=lay.index, angle=0.0,
                              target=target, precursor=precursor, ends=ends))
    joint = Joint("O", tuple((p[0].index, p[6]) for p in parts))
    return FrameworkBuild(
        design=design, ribbons=tuple(ribbons), center=c, solved=tuple(range(n)),
        copies=tuple(Copy(i) for i in range(n)), joints=(joint,), beta=float(beta),
    )


def _with_width(target, width):
    return replace(target, width=np.asarray(width, dtype=float))
