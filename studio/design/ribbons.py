"""Build a central design: ribbon 0 from the design variables, then the n
ribbons as its rotations about the X axis through O by k pi / n."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from studio.design.central import (
    CentralDesign,
    half_points,
    sample_sequence,
    slenderness_problem,
    thickness_of,
)
from studio.design.centroid import RTOL, integrate_centroid, projection_path
from studio.design.errors import DesignError
from studio.design.loads import EndLoad, end_loads
from studio.design.precursor import OUTLINE_PER_ELEMENT, Precursor, build_precursor, flat_state
from studio.design.strategy import Copy, FrameworkBuild
from studio.design.surfaces import _memo, resolve_surface, symmetry_problem
from studio.design.target import TargetRibbon, hold_radius, state_width, target_ribbon
from studio.design.validity import check_points
from studio.design.width import normalised_width, profiled_width
from studio.geometry.surface import SurfaceError


@dataclass(frozen=True)
class Ribbon:
    """One ribbon of a design: its target, its flat precursor and its end loads."""

    index: int
    angle: float  # rad, rotation of ribbon 0 about X through O
    target: TargetRibbon
    precursor: Precursor
    ends: tuple[EndLoad, EndLoad]

    @property
    def Ls(self) -> float:
        return self.target.Ls

    @property
    def thickness(self) -> float:
        return self.precursor.thickness


#: a built design (kept under its old name: exports and views take any framework)
DesignBuild = FrameworkBuild


def _sequence_names(k: int) -> list:
    return [None] + [f"A{i + 1}" if k > 1 else "A" for i in range(k)] + [None] * (k + 2)


def below_platform(surface) -> str | None:
    """Why the surface cannot be reached by ribbons buckling up from X = 0, or
    None; memoised per surface (it depends on nothing else)."""
    memo = _memo(surface)
    if "below_platform" not in memo:
        memo["below_platform"] = _below_platform(surface)
    return memo["below_platform"]


def _below_platform(surface) -> str | None:
    c = np.asarray(surface.domain.center, dtype=float)
    apex = float(np.asarray(surface.lift(c[:1], c[1:]), dtype=float)[0])
    if apex > 0.0:
        return None
    # a surface on the side x < 0 gave a 'successful' solve with delta-bar 234 %
    return (
        f"the surface over the centre of D lies at x = {apex:.4g} mm, not above the platform: "
        "ribbons buckle up from X = 0 towards +X, so the surface must stand on its +X side "
        "(side 'x > 0', F < 0 inside the body)"
    )


def _sequence_labels(k: int) -> list[str]:
    """L, A1..Ak, O, -Ak..-A1, R: the names of the projection's points."""
    a = [f"A{i + 1}" if k > 1 else "A" for i in range(k)]
    return ["L", *a, "O", *(f"-{n}" for n in reversed(a)), "R"]


def _named_coincidence(problem: str, k: int) -> str:
    """'sample points 1 and 2 ... coincide' said with the points' names (A and O)."""
    m = re.match(r"sample points (\d+) and (\d+) of the centroid line coincide$", problem)
    if not m:
        return problem
    labels = _sequence_labels(k)
    i, j = int(m.group(1)), int(m.group(2))
    if i > k:  # the mirrored half repeats the first: name the points the user gave
        i, j = len(labels) - 1 - j, len(labels) - 1 - i
    if labels[i] == "L":  # the user's point is the later one of the pair
        i, j = j, i
    return (
        f"sample point {labels[i]} coincides with {labels[j]} (the centroid line runs "
        f"{', '.join(labels)}): move it apart"
    )


def check_design(design: CentralDesign, surface=None) -> list[str]:
    """Every reason the design cannot be built (empty when it can)."""
    if surface is None:
        try:
            surface = resolve_surface(design.surface)
        except DesignError as exc:
            return [str(exc)]
    try:
        problem = symmetry_problem(surface, design.n_ribbons) or below_platform(surface)
        if problem:
            return [problem]
        seq = sample_sequence(design, surface)
        k = len(half_points(design, surface))
        problems = check_points(surface, seq, _sequence_names(k))
    except SurfaceError as exc:
        # a surface query the user's surface cannot answer (its lift finds no
        # root, a rim point is missing) is a reason, like any other problem
        return [str(exc)]
    problems = [_named_coincidence(p, k) for p in problems]
    if any("cusp" in p or "crosses" in p for p in problems):
        # the commonest slip: A placed on the R half, so the line doubles back
        center, A, R = seq[k + 1], seq[1], seq[-1]
        if np.dot(A - center, R - center) > 0.0:
            problems.append("A1 must lie on the L half of D (the line runs L, A, O, -A, R)")
    return problems


def central_problem_points(points, center, radius: float) -> str | None:
    """Why sample points lie inside the central joint, or None.

    Within a Ls of O (eq. 8's uniform centre) the n ribbons overlap and are cut
    as one united joint, so a sample point there would shape a wiggle of the
    beam model that the cut part does not have.
    """
    d = np.hypot(*(np.asarray(points, float).reshape(-1, 2) - np.asarray(center, float)).T)
    k = int(np.argmin(d))
    if d[k] >= radius:
        return None
    return (
        f"sample point {tuple(round(float(v), 4) for v in np.asarray(points)[k])} lies "
        f"{d[k]:.3g} mm from O, inside the central joint (a Ls = {radius:.3g} mm), where "
        "the ribbons are cut as one"
    )


#: largest |K1| w/2 a cut outline may have: at 1 the inner edge has a cusp
FOLD_LIMIT = 0.9


def outline_fold(S, psi, width) -> str | None:
    """Why the flat ribbon's outline would fold over itself, or None.

    The inner edge of a strip of width w whose centroid turns with in-plane
    curvature K1 has curvature K1 / (1 - |K1| w/2): it cusps at |K1| w/2 = 1
    and overlaps past it, so such a precursor cannot be cut. The full width
    (the sandwich's thin layer) is checked, since it is cut too. S and the
    flat tangent angle psi (rad) are sampled finely enough to see wiggles
    shorter than an element.
    """
    K1 = np.abs(np.gradient(np.asarray(psi, float), np.asarray(S, float)))
    ratio = K1 * 0.5 * np.asarray(width, float)
    k = int(np.argmax(ratio))
    if ratio[k] < FOLD_LIMIT:
        return None
    return (
        f"the flat ribbon's inner edge folds over at S = {S[k]:.3g} mm: its in-plane radius of "
        f"curvature {1.0 / K1[k]:.3g} mm is below half its width {0.5 * width[k]:.3g} mm "
        "(move the sample points away from O and from each other)"
    )


def build_ribbon0(
    design: CentralDesign, surface, rtol: float = RTOL, check: bool = True, method: str = "auto"
) -> Ribbon:
    """Ribbon 0 of a central design on ``surface`` (raises DesignError if invalid).

    ``method`` picks the centroid solver (see ``integrate_centroid``): "auto"
    (collocation where it can vouch for its result, else integration) or "rk".
    """
    if check:
        problems = check_design(design, surface)
        if problems:
            raise DesignError("; ".join(problems))
    seq = sample_sequence(design, surface)
    path = projection_path(seq)
    k = len(half_points(design, surface))
    line = integrate_centroid(
        surface, path, start_knot=k + 1, symmetric=True, rtol=rtol, method=method
    )
    n, a = design.n_ribbons, design.central_fraction
    Ls = line.length
    if check:
        inner = central_problem_points(half_points(design, surface), line.start_yz, a * Ls)
        if inner:
            raise DesignError(inner)
    # one dense evaluation on the outline's fine grid; nodes are every OUTLINE_PER_ELEMENT-th
    every = OUTLINE_PER_ELEMENT
    S_fine = np.linspace(0.0, Ls, every * design.elements + 1)
    states = line.state(S_fine)
    nodes = slice(None, None, every)
    rho_hold = hold_radius(line, a)
    target = target_ribbon(line, S_fine[nodes], states[nodes], n, a, rho_hold)
    thickness = thickness_of(design.thickness, Ls)
    if check:
        slender = slenderness_problem(thickness, Ls)
        if slender:
            raise DesignError(slender)
    flat_ref, psi_ref = flat_state(states[[0, -1]], line.start_yz, 0.0)
    beta, ends = end_loads(target, psi_ref, flat_ref, line.start_yz, design.release)
    full_fine = state_width(line, S_fine, states, rho_hold, n, a)
    if check:
        fold = outline_fold(S_fine, states[:, 2], full_fine)
        if fold:
            raise DesignError(fold)
    if design.width_profile is not None:
        width_fine = profiled_width(full_fine, S_fine, Ls, design.width_profile, design.min_width)
    else:
        width_fine = full_fine * normalised_width(S_fine, Ls, design.widths)
    precursor = build_precursor(S_fine, states, line.start_yz, every, width_fine, thickness, beta)
    return Ribbon(index=0, angle=0.0, target=target, precursor=precursor, ends=ends)


def _rotation_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotate_ribbon(ribbon: Ribbon, index: int, angle: float, center) -> Ribbon:
    """``ribbon`` turned by ``angle`` (rad) about the X axis through O = (0, *center)."""
    return rotated_ribbons(ribbon, [index], [angle], center)[0]


def _replaced(obj, changes: dict):
    """``dataclasses.replace(obj, **changes)`` for the frozen, field-only
    dataclasses of a ribbon (no __post_init__, no init=False fields), without
    re-running __init__: replace's keyword processing was ~40 % of turning a
    star's n - 1 copies."""
    new = object.__new__(type(obj))
    d = new.__dict__
    d.update(obj.__dict__)
    d.update(changes)
    return new


def rotated_ribbons(ribbon: Ribbon, indices, angles, center) -> list[Ribbon]:
    """``ribbon`` turned by each of ``angles`` (rad) about the X axis through
    O = (0, *center), numbered ``indices``: every array is turned by all the
    rotations in one stacked product (a ribbon has ~20 arrays to turn)."""
    R = np.stack([_rotation_x(a) for a in angles]).transpose(0, 2, 1)  # (K, 3, 3), R^T
    o = np.array([0.0, *np.asarray(center, dtype=float)])
    K = len(R)

    def pt(a):
        return (np.asarray(a) - o) @ R + o

    def vec(a):
        return np.asarray(a) @ R

    t = ribbon.target
    tf = {k: f(getattr(t, k)) for k, f in (("points", pt), ("e1", vec), ("e2", vec),
                                           ("e3", vec), ("e1_star", vec))}
    p = ribbon.precursor
    pf = {k: f(getattr(p, k)) for k, f in (("points", pt), ("E1", vec), ("E2", vec),
                                           ("E3", vec), ("outline_left", pt),
                                           ("outline_right", pt))}
    ef = [{k: f(getattr(e, k)) for k, f in (("target_point", pt), ("precursor_point", pt),
                                            ("displacement", vec), ("rotation", vec),
                                            ("axis", vec))} for e in ribbon.ends]
    out = []
    for k in range(K):
        target = _replaced(t, {name: v[k] for name, v in tf.items()})
        precursor = _replaced(p, {name: v[k] for name, v in pf.items()})
        ends = tuple(_replaced(e, {name: v[k] for name, v in f.items()})
                     for e, f in zip(ribbon.ends, ef, strict=True))
        out.append(Ribbon(index=int(indices[k]), angle=ribbon.angle + float(angles[k]),
                          target=target, precursor=precursor, ends=ends))
    return out


def build_central(
    design: CentralDesign, surface=None, rtol: float = RTOL, method: str = "auto"
) -> FrameworkBuild:
    """All n ribbons of a central design (surface resolved from the design if None)."""
    if surface is None:
        surface = resolve_surface(design.surface)
    r0 = build_ribbon0(design, surface, rtol=rtol, method=method)
    center = np.asarray(surface.domain.center, dtype=float)
    n = design.n_ribbons
    ks = range(1, n)
    ribbons = (r0, *rotated_ribbons(r0, ks, [k * math.pi / n for k in ks], center))
    # ribbon 0 alone is the frame model: the n-fold star loads the joint at O
    # with zero net force and moment, so the other ribbons are its rotations
    return FrameworkBuild(
        design=design, ribbons=ribbons, center=center, solved=(0,),
        copies=tuple(Copy(0, k * math.pi / n) for k in range(n)), beta=r0.precursor.beta,
    )
