"""Build a sliced framework (Sec. 3, Fig. 5(a)): every slice's target, the
connector through their middles, the flat precursor of the whole framework,
the end loads at the bonded ends and the rigid joints where the connector
crosses the slices.

Readings (docs/strategies.md says why):
- A slice's centroid is the mean of its two cutting lines at the same
  parameter (eq. 19), both lines and the centroid interpolated with the
  centroid's chord-length knots, as the caged strategy does; its two ends
  are the chord ends at the mean across coordinate of the lines' ends (the
  mean of two boundary points lies inside D, where the ribbon would end in
  mid-air). Its width is eq. 20 measured in the projection, held over
  |S - S_M| < a Ls about its middle M, where the connector crosses it.
- A slice's "central point" (the paper's) is its middle sample point M,
  the mean of the two lines' M: the connector is the interpolating cubic
  through the slices' M in order, lifted onto the surface like any centroid,
  with a node at each M. Its own two ends are the outer slices' middles: it
  ends at the joints with slices 1 and n, in the air, and is not bonded to
  the platform (Fig. 5(a) draws no connector end on the plane). Its width is
  ``connector_width`` (default: the slices' mean width at their middles),
  uniform.
- The joints are rigid (as the caged joint, and the paper's phi): in the
  flat precursor each slice is placed so that its M lies on the connector's
  flat node and the angle between the two flat tangents is the angle between
  the target tangents in the tangent plane at M. The connector's flat curve
  sets the framework; one in-plane orientation beta about C (the connector's
  middle sample point) turns it all (studio.design.loads.framework_beta);
  C is also the C_centroid of eq. 9.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from studio.design.caged_build import CutLines, _arm_width, _psi_at_joint
from studio.design.central import slenderness_problem, thickness_of
from studio.design.centroid import (
    MAX_EVALUATIONS,
    CentroidLine,
    SurfaceField,
    _integrate_centroid,
    _ScalarRhs,
    _TooManySteps,
    integrate_centroid,
    local_geometry,
    projection_path,
)
from studio.design.errors import DesignError
from studio.design.loads import end_loads_at, framework_beta, wrap_angle
from studio.design.precursor import OUTLINE_PER_ELEMENT, build_precursor, flat_state
from studio.design.ribbons import Ribbon, below_platform, outline_fold
from studio.design.sliced import (
    END_SLOTS,
    MID_SLOT,
    PLANE_TOL,
    SLOTS,
    LineSlicing,
    SlicedDesign,
    Slicing,
    _extent,
    chords,
    cuts_of,
    dense_line_points,
    frame,
    lift_near,
    member,
    plane_problem,
    slicing,
)
from studio.design.strategy import Copy, FrameworkBuild, Joint
from studio.design.surfaces import _memo, resolve_surface
from studio.design.target import target_ribbon
from studio.design.validity import _segments_cross, path_problems, proper_crossings
from studio.geometry.expr import EvaluationLimit, evaluation_budget
from studio.geometry.surface import SurfaceError

#: samples of a whole cutting line for the inside-D and crossing checks
LINE_SAMPLES = 48
#: how far (times the strip width) a cutting line may stray outside D
STRAY = 0.1
#: integration tolerance of the slices and the connector (as the caged build's)
SLICED_RTOL = 1e-9
#: integrated slice centroids kept per surface: a drag or an optimizer step
#: moves a few sample points, so most slices of the next design are the same
LINE_CACHE = 64


def _centroid(surface, lay, rtol: float):
    """A slice's integrated centroid, from its middle M to both ends on the
    plane, from the per-surface cache when the same projection was seen."""
    cache = _memo(surface).setdefault("sliced_lines", OrderedDict())
    key = (lay.points.tobytes(), float(rtol))
    line = cache.get(key)
    if line is None and lay.mid != MID_SLOT:
        line = _loop_centroid(surface, lay, rtol)
        cache[key] = line
    elif line is None:
        line = integrate_centroid(surface, lay.path, start_knot=lay.mid, rtol=rtol)
        cache[key] = line
        while len(cache) > LINE_CACHE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return line


#: the evaluation budget of a slice along a parameter line, in units of the
#: centroid's own MAX_EVALUATIONS: such a line is a whole loop over 17 cubic
#: pieces (eq. 29's ring), ~3000 steps of 13 normals each found by inverting
#: the parametrization, 1.1e5-1.3e5 evaluations (0.2 s CPU) on eq. 29
LOOP_BUDGET = 4


def _loop_centroid(surface, lay, rtol: float) -> CentroidLine:
    """integrate_centroid for a slice along a parameter line, with
    LOOP_BUDGET times its evaluation budget (the same refusals otherwise)."""
    try:
        with evaluation_budget(LOOP_BUDGET * MAX_EVALUATIONS):
            return _integrate_centroid(surface, lay.path, start_knot=lay.mid, rtol=rtol)
    except EvaluationLimit:
        raise DesignError(f"the centroid line needs more than {LOOP_BUDGET * MAX_EVALUATIONS} "
                          "evaluations of the surface: its normal is too costly to follow "
                          "there") from None


class SliceLayout(CutLines):
    """The projection of one slice: its two cutting lines through A, B, M, C,
    D (or, along parameter lines, through those and the points halfway) and
    its centroid (mm); ``mid`` is M's index among the lines' points."""

    def __init__(self, index: int, lines: np.ndarray, ends: np.ndarray):
        super().__init__(index, [lines[0], lines[1]], ends)
        self.mid = (len(self.points) - 1) // 2

    def dense(self) -> list[np.ndarray]:
        """Both cutting lines sampled at LINE_SAMPLES + 1 parameters."""
        u = np.linspace(self.knots[0], self.knots[-1], LINE_SAMPLES + 1)
        return [spl(u) for spl in self.splines]


def _first_crossing(polys: list[np.ndarray], skip=None) -> tuple[int, int, np.ndarray] | None:
    """The first pair of polylines (indices) that cross properly and where, or None."""
    segs, who = [], []
    for k, p in enumerate(polys):
        if len(p) >= 2:
            segs.append(np.stack([p[:-1], p[1:]], axis=1))
            who.append(np.full(len(p) - 1, k))
    if len(segs) < 2:
        return None
    s, w = np.concatenate(segs), np.concatenate(who)
    i, j = np.triu_indices(len(s), k=1)
    keep = w[i] != w[j]
    if skip is not None:
        keep &= ~skip(w[i], w[j])
    i, j = i[keep], j[keep]
    scale = float(np.max(np.hypot(*(s[:, 1] - s[:, 0]).T))) ** 2
    hit = proper_crossings(s[i, 0], s[i, 1], s[j, 0], s[j, 1], 1e-9 * scale)
    if not hit.any():
        return None
    k = int(np.flatnonzero(hit)[0])
    return int(w[i[k]]), int(w[j[k]]), 0.5 * (s[i[k], 0] + s[i[k], 1])


def _centroid_ends(surface, sl: Slicing, cuts: np.ndarray) -> np.ndarray:
    """Each slice's centroid ends (n, 2, 2) mm: the chord ends at the mean
    across coordinate of its two lines' A (and D)."""
    if isinstance(sl, LineSlicing):
        b, _ = sl.br(cuts[:, :, [0, 4]].reshape(-1, 2))
        bm = b.reshape(len(cuts), 2, 2).mean(axis=1)  # (n, 2 ends)
        return np.stack([sl.yz(bm[:, 0], np.zeros(len(cuts))),
                         sl.yz(bm[:, 1], np.ones(len(cuts)))], axis=1)
    d, n = frame(sl.direction)
    b = (cuts[:, :, [0, 4]] - sl.center) @ n  # (n, 2 lines, 2 ends)
    bm = b.mean(axis=1)  # (n, 2)
    a = chords(surface, sl.direction, bm.ravel()).reshape(len(cuts), 2, 2)
    a_end = np.stack([a[:, 0, 0], a[:, 1, 1]], axis=1)  # A end at a0, D end at a1
    return sl.center + bm[..., None] * n + a_end[..., None] * d


def check_layout(design: SlicedDesign, surface):
    """Every reason the cutting lines make no framework (each naming the slice),
    the slices' layouts, the slicing and the connector's projection path."""
    problem = below_platform(surface)
    if problem:
        return [problem], [], None, None
    try:
        sl = slicing(design, surface)
    except DesignError as exc:
        return [str(exc)], [], None, None
    lines_family = isinstance(sl, LineSlicing)
    if design.direction is not None and not lines_family:
        problem = plane_problem(surface, sl.direction)
        if problem:
            return [problem], [], sl, None
    try:
        cuts = cuts_of(design, surface)
        ends = _centroid_ends(surface, sl, cuts)
    except DesignError as exc:
        return [str(exc)], [], sl, None
    out: list[str] = []
    n = design.n_slices
    tol = PLANE_TOL * _extent(surface)
    # every bonded end must stand on the plane x = 0
    tips = np.concatenate([cuts[:, :, END_SLOTS].reshape(-1, 2), ends.reshape(-1, 2)])
    x = lift_near(surface, tips)
    names = [f"{SLOTS[e]}{ln + 1}" for ln in (0, 1) for e in END_SLOTS]
    for j in range(len(tips)):
        if np.isfinite(x[j]) and abs(x[j]) <= tol:
            continue
        if j < n * 4:
            k, what = j // 4, f"its end {names[j % 4]}"
        else:
            k, what = (j - n * 4) // 2, f"its centroid's end {'AD'[(j - n * 4) % 2]}"
        out.append(f"slice {k + 1}: {what} at (y, z) = ({tips[j, 0]:.4g}, {tips[j, 1]:.4g}) mm "
                   f"lies x = {x[j]:.4g} mm above the assembly plane x = 0 (a bonded end must "
                   "stand on the platform: move it back along the boundary)")
    inner = cuts[:, :, 1:4].reshape(-1, 2)
    inside = member(surface, inner).reshape(n, 2, 3)
    for k in range(n):
        for ln in (0, 1):
            for i in range(3):
                if not inside[k, ln, i]:
                    p = cuts[k, ln, i + 1]
                    out.append(f"slice {k + 1}: sample point {SLOTS[i + 1]}{ln + 1} "
                               f"({p[0]:.4g}, {p[1]:.4g}) lies outside D")
    if out:
        return out, [], sl, None
    try:
        shapes = dense_line_points(sl, cuts) if lines_family else cuts
    except DesignError as exc:
        return [str(exc)], [], sl, None
    layouts = []
    for k in range(n):
        try:
            layouts.append(SliceLayout(k, shapes[k], ends[k]))
        except DesignError as exc:
            out.append(f"slice {k + 1}: {exc}")
    if out:
        return out, layouts, sl, None
    dense = [(lay, ln, p) for lay in layouts for ln, p in enumerate(lay.dense())]
    pts = np.concatenate([p[1:-1] for _, _, p in dense])
    ok = member(surface, pts)
    if not ok.all():
        # a cutting line bounds a ribbon's width, not where it stands: a small
        # excursion outside D next to a bonded end (where the cubic leaves a
        # curved boundary at an angle) is kept; the centroid must stay inside
        _, _, far = surface.domain.nearest_boundary_point(pts[~ok, 0], pts[~ok, 1])
        ok[np.flatnonzero(~ok)[far <= STRAY * sl.delta]] = True
    ok = ok.reshape(len(dense), LINE_SAMPLES - 1)
    for (lay, ln, p), good in zip(dense, ok, strict=True):
        if not good.all():
            out.append(f"slice {lay.index + 1}: cutting line {ln + 1} leaves D between its "
                       "sample points")
        elif _segments_cross(p):
            out.append(f"slice {lay.index + 1}: cutting line {ln + 1} crosses itself")
    for lay in layouts:
        out += [f"slice {lay.index + 1}: {p}" for p in path_problems(surface, lay.path)]
    if out:
        return out, layouts, sl, None
    hit = _first_crossing([p for _, _, p in dense])
    if hit:
        a, b, where = hit
        (la, lna), (lb, lnb) = (dense[a][0].index, dense[a][1]), (dense[b][0].index, dense[b][1])
        what = ("its cutting lines 1 and 2 cross" if la == lb else
                f"cutting line {lna + 1} crosses cutting line {lnb + 1} of slice {lb + 1}")
        return ([f"slice {la + 1}: {what} near ({where[0]:.3g}, {where[1]:.3g}) mm (ribbons "
                 "must not overlap: move the sample points apart)"], layouts, sl, None)
    try:
        conn = projection_path(np.array([lay.points[lay.mid] for lay in layouts]))
    except DesignError as exc:
        return [f"connector: {exc}"], layouts, sl, None
    problems = [f"connector: {p}" for p in path_problems(surface, conn)]
    return problems, layouts, sl, conn


def _connector_line(surface, path, start: int, rtol: float) -> CentroidLine:
    """The connector's centroid on the surface, integrated from knot ``start``
    to both ends of its path: the ends are the outer slices' middles, in the
    air, so the integration stops on the path parameter, not on the plane."""
    try:
        with evaluation_budget(MAX_EVALUATIONS):
            return _integrate_connector(surface, path, start, rtol)
    except EvaluationLimit:
        raise DesignError(f"connector: the centroid line needs more than {MAX_EVALUATIONS} "
                          "evaluations of the surface") from None
    except _TooManySteps:
        raise DesignError("connector: the centroid line needs too many integration steps "
                          "(the surface's normal varies too fast along it)") from None


def _integrate_connector(surface, path, start: int, rtol: float) -> CentroidLine:
    U = path.length
    u0 = float(path.knots[start])
    y0, z0 = path.points[start]
    X0 = float(np.asarray(surface.lift(np.array([y0]), np.array([z0])), float).ravel()[0])
    if not np.isfinite(X0):
        raise DesignError(f"connector: its point ({y0:g}, {z0:g}) lies outside D")
    scale = max(U, abs(X0), 1e-9)
    field = SurfaceField(surface, scale)
    e3 = local_geometry(field, path, [u0], [X0]).e3[0]
    psi0 = float(math.atan2(e3[2], e3[1]))
    if not math.isfinite(psi0):
        raise DesignError(f"connector: the surface has no normal over ({y0:g}, {z0:g}) mm")
    rhs = _ScalarRhs(field, path)
    state0 = np.array([u0, X0, psi0, y0, z0])
    s_max = 3.0 * U + 3.0 * abs(X0) + 1.0
    sols = {}
    for sign, u_end in ((-1.0, 0.0), (1.0, U)):
        if abs(u_end - u0) <= 1e-12 * U:
            raise DesignError("connector: its start lies at an end of its path")

        def event(_s, y, sign=sign, u_end=u_end):
            return sign * (u_end - y[0])

        event.terminal = True
        event.direction = -1.0
        res = solve_ivp(rhs, (0.0, sign * s_max), state0, method="DOP853", rtol=rtol,
                        atol=rtol * scale, dense_output=True, events=event)
        if res.status != 1 or not len(res.t_events[0]):
            raise DesignError("connector: the centroid line does not reach the outer slices")
        sols[sign] = (res.sol, abs(float(res.t_events[0][0])))
    (back, s_back), (fwd, s_fwd) = sols[-1.0], sols[1.0]
    return CentroidLine(path=path, field=field, backward=back, forward=fwd, s_back=s_back,
                        s_fwd=s_fwd, start_u=u0, start_yz=np.array([y0, z0]))


def _knot_S(line: CentroidLine) -> np.ndarray:
    """Arc length (mm) of the connector at each knot of its path."""
    knots = line.path.knots
    out = np.empty(len(knots))
    out[0], out[-1] = 0.0, line.length
    for k in range(1, len(knots) - 1):
        out[k] = brentq(lambda S, u=knots[k]: line.state([S])[0, 0] - u, 0.0, line.length,
                        xtol=1e-12 * line.length)
    return out


def _mesh_at(S_knots: np.ndarray, elements: int, every: int) -> tuple[np.ndarray, np.ndarray]:
    """Fine arc lengths (mm) whose every ``every``-th sample is a node, with a
    node at every knot (the elements split by the lengths between knots, at
    least 2 each); and the node index of each knot."""
    seg = np.diff(S_knots)
    counts = np.maximum(2, np.round(elements * seg / seg.sum()).astype(int))
    S_nodes = [np.array([S_knots[0]])]
    for k, m in enumerate(counts):
        S_nodes.append(np.linspace(S_knots[k], S_knots[k + 1], m + 1)[1:])
    S_nodes = np.concatenate(S_nodes)
    t = np.linspace(0.0, 1.0, every + 1)[:-1]
    fine = (S_nodes[:-1, None] + np.diff(S_nodes)[:, None] * t[None, :]).ravel()
    return np.append(fine, S_nodes[-1]), np.concatenate([[0], np.cumsum(counts)])


def _slice_mesh(line, elements: int, every: int) -> tuple[np.ndarray, int]:
    """As _mesh_at for a slice, whose one knot inside is its middle M."""
    fine, nodes = _mesh_at(np.array([0.0, line.start_S, line.length]), elements, every)
    return fine, int(nodes[1])


def _rotate(p: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]])


def _placed(states: np.ndarray, at: int, target_point, gamma: float) -> np.ndarray:
    """ODE states whose flat curve is turned by gamma (rad) about its fine
    sample ``at`` and moved so that sample lies at ``target_point`` (2,)."""
    out = np.array(states, dtype=float)
    rel = out[:, 3:] - out[at, 3:]
    out[:, 3:] = np.asarray(target_point, float) + _rotate(rel, gamma)
    out[:, 2] = out[:, 2] + gamma
    return out


def flat_overlap(ribbons, n: int, outlines: bool = False) -> str | None:
    """Why two slices of a built framework cross on the platform, or None:
    their flat centroids (``outlines``: the thick layer's cut edges). The
    connector crosses them by design and is not tested."""
    polys, who = [], []
    for k, rib in enumerate(ribbons[:n]):
        pre = rib.precursor
        edges = (pre.outline_left[::OUTLINE_PER_ELEMENT], pre.outline_right[::OUTLINE_PER_ELEMENT]
                 ) if outlines else (pre.points,)
        for edge in edges:
            polys.append(np.asarray(edge)[:, 1:])
            who.append(k)
    who = np.array(who)
    hit = _first_crossing(polys, skip=lambda a, b: who[a] == who[b])
    if not hit:
        return None
    a, b, where = hit
    what = "flat outline" if outlines else "flat centroid"
    return (f"slice {who[a] + 1}: its {what} crosses slice {who[b] + 1}'s near "
            f"({where[0]:.3g}, {where[1]:.3g}) mm on the platform (the precursor is one cut "
            "part: use fewer slices or move their lines apart)")


def build_sliced(design: SlicedDesign, surface=None, rtol: float = SLICED_RTOL
                 ) -> FrameworkBuild:
    """The framework of a sliced design (surface resolved from the design if None).

    Ribbons 0..n-1 are the slices, ribbon n the connector. Raises DesignError
    naming the slice and the reason for an invalid layout.
    """
    if surface is None:
        surface = resolve_surface(design.surface)
    try:
        problems, layouts, _, conn_path = check_layout(design, surface)
    except SurfaceError as exc:
        raise DesignError(str(exc)) from None
    if problems:
        raise DesignError("; ".join(problems))
    n, a, every = design.n_slices, design.central_fraction, OUTLINE_PER_ELEMENT
    lines = []
    for lay in layouts:
        try:
            lines.append(_centroid(surface, lay, rtol))
        except DesignError as exc:
            raise DesignError(f"slice {lay.index + 1}: {exc}") from None
    start = n // 2
    conn = _connector_line(surface, conn_path, start, rtol)
    Ls_all = [ln.length for ln in lines] + [conn.length]
    thickness = thickness_of(design.thickness, float(np.mean(Ls_all)))
    slender = slenderness_problem(thickness, min(Ls_all))
    if slender:
        raise DesignError(slender)
    parts = []
    for lay, line in zip(layouts, lines, strict=True):
        S_fine, mid = _slice_mesh(line, design.elements, every)
        states = line.state(S_fine)
        target = target_ribbon(line, S_fine[::every], states[::every], n, a)
        Ls, S_M = line.length, line.start_S
        w_fine = lay.width(states[:, 0])
        hold = float(lay.width(line.state([max(S_M - a * Ls, 0.0)])[:, 0])[0])
        w_fine = np.where(np.abs(S_fine - S_M) < a * Ls, hold, w_fine)
        parts.append({"line": line, "S": S_fine, "states": states, "mid": mid,
                      "target": replace(target, width=w_fine[::every]), "w": w_fine,
                      "hold": hold})
    # the connector, with a node at every slice's middle
    S_fine, knot_nodes = _mesh_at(_knot_S(conn), design.elements, every)
    states = conn.state(S_fine)
    target = target_ribbon(conn, S_fine[::every], states[::every], n, a)
    width = design.connector_width or float(np.mean([p["hold"] for p in parts]))
    w_fine = np.full(len(S_fine), width)
    parts.append({"line": conn, "S": S_fine, "states": states, "mid": int(knot_nodes[start]),
                  "target": replace(target, width=w_fine[::every]), "w": w_fine})
    for k, p in enumerate(parts):
        fold = outline_fold(p["S"], p["states"][:, 2], p["w"])
        if fold:
            who = "connector" if k == n else f"slice {k + 1}"
            raise DesignError(f"{who}: {fold}")
    # place every flat slice on the connector's flat curve, the joint angles kept
    cp = parts[n]
    for k in range(n):
        p = parts[k]
        node = int(knot_nodes[k])
        at_c = node * every
        at_s = p["mid"] * every
        turn_c = cp["states"][at_c, 2] - _psi_at_joint(cp["target"], node)
        gamma = float(wrap_angle(_psi_at_joint(p["target"], p["mid"]) + turn_c
                                 - p["states"][at_s, 2]))
        p["states"] = _placed(p["states"], at_s, cp["states"][at_c, 3:], gamma)
    center = np.asarray(cp["states"][cp["mid"] * every, 3:], dtype=float).copy()
    refs = []
    for p in parts[:n]:
        flat, psi = flat_state(p["states"][[0, -1]], center, 0.0)
        p["flat_ref"], p["psi_ref"] = flat, psi
        refs.append((p["target"], psi, flat))
    beta = framework_beta(refs, center, design.release)
    ribbons = []
    for k, p in enumerate(parts):
        widths = None if design.widths is None else design.widths[k]
        line = p["line"]
        w = p["w"] * _arm_width(p["S"], line.start_S, line.length, widths)
        precursor = build_precursor(p["S"], p["states"], center, every, w, thickness, beta)
        ends = () if k == n else end_loads_at(p["target"], p["psi_ref"], p["flat_ref"],
                                              center, beta, design.wedge)
        ribbons.append(Ribbon(index=k, angle=0.0, target=p["target"], precursor=precursor,
                              ends=ends))
    # crossing centroids cannot be cut from one sheet at any width; outlines
    # that merely touch can be narrowed apart by the width variables, so they
    # are reported (flat_overlap(..., outlines=True)), not refused
    overlap = flat_overlap(ribbons, n)
    if overlap:
        raise DesignError(overlap)
    joints = tuple(Joint(f"M{k + 1}", ((k, parts[k]["mid"]), (n, int(knot_nodes[k]))))
                   for k in range(n))
    return FrameworkBuild(
        design=design, ribbons=tuple(ribbons), center=center, solved=tuple(range(n + 1)),
        copies=tuple(Copy(i) for i in range(n + 1)), joints=joints, beta=float(beta),
    )
