"""End loads of a ribbon: where each clamped end goes and how its wedge turns it.

Our reading of U_app1..4 (see docs/architecture.md): the wedge is a rigid
bonding face, so it imposes the end's whole section frame. What a wedge on
the substrate can build is an incline about the horizontal axis V =
unit(E1 x e1) by alpha = arccos(E1 . e1), which carries the flat section
normal E1 = -X onto the target normal e1. That incline carries the flat end
tangent E3 onto e3 only if E3 already has the right in-plane direction; what
is left is a twist tau about e1, which a flat ribbon bonded onto the face
cannot take (it would have to bend in its own plane).

The precursor's in-plane orientation beta about O decides both the end
tangents' directions and where the bonding sites sit. An equal-biaxial
release of the pre-stretched substrate moves every site along its ray from
O, so by default ("radial") beta puts each precursor end on the ray through
its target end (for the centrosymmetric central ribbon: the L->R chords
aligned) and tau is what it is: reported, not built. The alternative
("frame") picks beta to cancel tau, so the wedge imposes the whole target end
frame, but then the ends move off their rays, which that substrate does not
do. Straight meridians have tau = 0 and beta = 0 either way. Where the rim
is horizontal (alpha ~ 0, the sinusoid) V is undefined: the pad is flat,
the rotation is the identity.

``rotation`` is the incline the wedge builds (a rotation vector, rad, global
frame); it equals the full frame map Q = T_target T_flat^T when tau = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from studio.design.precursor import flat_frames
from studio.design.target import TargetRibbon

#: incline below which an end counts as flat (rad)
FLAT_END = 1e-9


@dataclass(frozen=True)
class EndLoad:
    """The prescribed motion of one clamped end (mm, rad, global frame)."""

    name: str  # "L" or "R"
    node: int
    S: float  # mm
    target_point: np.ndarray  # (3,)
    precursor_point: np.ndarray  # (3,)
    displacement: np.ndarray  # (3,) U = target - precursor
    rotation: np.ndarray  # (3,) rotation vector of the wedge's incline
    axis: np.ndarray  # (3,) V, unit; zeros for a flat end
    incline: float  # alpha, rad
    twist: float  # tau, rad: rotation about e1 the wedge cannot build


def wrap_angle(a):
    """Angles (rad) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _cross3(a, b) -> tuple[float, float, float]:
    # in floats: np.cross costs ~20 us on two 3-vectors
    a0, a1, a2 = (float(v) for v in a)
    b0, b1, b2 = (float(v) for v in b)
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def _incline(E1: np.ndarray, e1: np.ndarray) -> tuple[np.ndarray, float]:
    v = _cross3(E1, e1)
    sv = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    alpha = math.atan2(sv, sum(float(p) * float(q) for p, q in zip(E1, e1, strict=True)))
    if alpha < FLAT_END or sv == 0.0:
        return np.zeros(3), 0.0
    return np.array(v) / sv, alpha


def rotate(axis: np.ndarray, angle: float, v: np.ndarray) -> np.ndarray:
    """``v`` (3,) turned by ``angle`` (rad) about the unit ``axis`` (Rodrigues'
    formula: scipy's Rotation costs ~50 us a call for the same 3-vector)."""
    c, s = math.cos(angle), math.sin(angle)
    k = np.asarray(axis, dtype=float)
    v = np.asarray(v, dtype=float)
    kxv = np.array([k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2],
                    k[0] * v[1] - k[1] * v[0]])
    return v * c + kxv * s + k * (float(k @ v) * (1.0 - c))


def _twist(axis, alpha, E3, e1, e3) -> float:
    """Signed angle about e1 from the inclined flat tangent to e3 (rad)."""
    t = rotate(axis, alpha, E3)
    c = _cross3(t, e3)
    e1 = [float(v) for v in e1]
    return math.atan2(c[0] * e1[0] + c[1] * e1[1] + c[2] * e1[2],
                      sum(float(p) * float(q) for p, q in zip(t, e3, strict=True)))


def _chord_angle(a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    return math.atan2(float(d[2]), float(d[1]))


#: how the bonding sites move when the substrate is released (see module docstring)
RELEASES = ("radial", "frame")


def end_loads(
    target: TargetRibbon, psi_ref: np.ndarray, flat_ref: np.ndarray, center: np.ndarray,
    release: str = "radial",
) -> tuple[float, tuple[EndLoad, EndLoad]]:
    """Choose beta and compute both end loads.

    ``release`` "radial" (default): beta puts each precursor end on the ray
    from O through its target end, as an equal-biaxial release of the
    pre-stretched substrate moves every bonding site radially; the wedge then
    builds its incline and the twist tau it cannot build is reported.
    "frame": beta cancels tau, so the wedge imposes the whole target end
    frame, at the price of ends that move off their rays (a release the
    isotropic substrate does not make; kept for comparison).

    ``psi_ref`` (2,) are the flat tangent angles and ``flat_ref`` (2, 3) the
    flat points of the ends L and R in the reference orientation (beta = 0);
    ``center`` (2,) is O. Returns (beta, (L, R)).
    """
    nodes = (0, target.n_elements)
    e1 = target.e1[list(nodes)]
    e3 = target.e3[list(nodes)]
    E1, _, E3 = flat_frames(psi_ref)
    inclines = [_incline(E1[k], e1[k]) for k in range(2)]
    tau0 = np.array([_twist(v, a, E3[k], e1[k], e3[k]) for k, (v, a) in enumerate(inclines)])
    tilted = [a > 0.0 for _, a in inclines]
    if release not in RELEASES:
        raise ValueError(f"release must be one of {RELEASES}, got {release!r}")
    if release == "frame" and any(tilted):
        t = tau0[tilted]
        # tau_k(beta) = tau0_k + s beta with s = +-1; pick the beta (and sign) that
        # leaves the least twist, checked on the frames themselves below
        mean = math.atan2(float(np.sum(np.sin(t))), float(np.sum(np.cos(t))))
        candidates = (-mean, mean)
    else:
        chord_t = _chord_angle(target.points[0], target.points[-1])
        chord_f = _chord_angle(flat_ref[0], flat_ref[1])
        candidates = (float(wrap_angle(chord_t - chord_f)),)
    best = None
    for beta in candidates:
        _, _, E3b = flat_frames(psi_ref + beta)
        taus = np.array(
            [_twist(v, a, E3b[k], e1[k], e3[k]) for k, (v, a) in enumerate(inclines)]
        )
        cost = float(np.sum(taus[tilted] ** 2)) if any(tilted) else 0.0
        if best is None or cost < best[0] - 1e-15:
            best = (cost, float(beta), taus)
    _, beta, _ = best
    return beta, end_loads_at(target, psi_ref, flat_ref, center, beta)


#: what a wedge imposes on its end: the incline it builds, or the whole target frame
WEDGES = ("incline", "full")


def end_loads_at(
    target: TargetRibbon, psi_ref: np.ndarray, flat_ref: np.ndarray, center: np.ndarray,
    beta: float, wedge: str = "incline",
) -> tuple[EndLoad, EndLoad]:
    """Both end loads of a precursor turned by ``beta`` (rad) about O (see end_loads).

    ``wedge`` "incline" (default): the rotation is the incline a wedge on the
    substrate builds, and the twist tau it cannot build is reported. "full":
    the rotation carries the flat end frame onto the whole target end frame
    (the incline and tau), the idealised reading a framework cannot get from
    its one in-plane orientation beta; kept to compare the readings.
    """
    if wedge not in WEDGES:
        raise ValueError(f"wedge must be one of {WEDGES}, got {wedge!r}")
    nodes = (0, target.n_elements)
    e1 = target.e1[list(nodes)]
    e3 = target.e3[list(nodes)]
    E1, _, E3b = flat_frames(np.asarray(psi_ref, dtype=float) + beta)
    inclines = [_incline(E1[k], e1[k]) for k in range(2)]
    taus = [_twist(v, a, E3b[k], e1[k], e3[k]) for k, (v, a) in enumerate(inclines)]
    center = np.asarray(center, dtype=float)
    c, s = math.cos(beta), math.sin(beta)
    ends = []
    for k, (name, node) in enumerate(zip(("L", "R"), nodes, strict=True)):
        d = flat_ref[k, 1:] - center
        p = np.array([0.0, center[0] + c * d[0] - s * d[1], center[1] + s * d[0] + c * d[1]])
        axis, alpha = inclines[k]
        rotation = axis * alpha
        if wedge == "full":
            F1, F2, F3 = flat_frames(np.asarray(psi_ref, dtype=float)[k:k + 1] + beta)
            flat = np.column_stack([F1[0], F2[0], F3[0]])
            goal = np.column_stack([target.e1[node], target.e2[node], target.e3[node]])
            rotation = Rotation.from_matrix(goal @ flat.T).as_rotvec()
        ends.append(
            EndLoad(
                name=name,
                node=int(node),
                S=float(target.S[node]),
                target_point=target.points[node].copy(),
                precursor_point=p,
                displacement=target.points[node] - p,
                rotation=rotation,
                axis=axis,
                incline=float(alpha),
                twist=float(taus[k]),
            )
        )
    return ends[0], ends[1]


def framework_beta(
    ribbons: list[tuple[TargetRibbon, np.ndarray, np.ndarray]], center: np.ndarray,
    release: str = "radial",
) -> float:
    """One in-plane orientation beta (rad) about O for a rigid framework.

    ``ribbons``: per ribbon (target, psi_ref, flat_ref) of its flat ends in
    the framework's reference orientation. The joint is rigid, so one beta
    turns every ribbon; the ends are not on rays at equal angles, so no beta
    puts every precursor end on its target end's ray. "radial" takes the
    circular mean of the ends' angular offsets (each off-ray angle is then
    as small as one rotation allows, and reported by the loads); "frame"
    minimises the sum of squared twists tau the wedges cannot build.
    """
    if release not in RELEASES:
        raise ValueError(f"release must be one of {RELEASES}, got {release!r}")
    c = np.asarray(center, dtype=float)
    offsets = []
    for target, _, flat_ref in ribbons:
        for k, node in enumerate((0, target.n_elements)):
            t = target.points[node, 1:] - c
            f = flat_ref[k, 1:] - c
            offsets.append(math.atan2(t[1], t[0]) - math.atan2(f[1], f[0]))
    offsets = np.asarray(offsets)
    radial = math.atan2(float(np.sum(np.sin(offsets))), float(np.sum(np.cos(offsets))))
    if release == "radial":
        return radial
    from scipy.optimize import minimize_scalar

    def cost(beta: float) -> float:
        total = 0.0
        for target, psi_ref, flat_ref in ribbons:
            for end in end_loads_at(target, psi_ref, flat_ref, c, beta):
                if end.incline > 0.0:
                    total += end.twist ** 2
        return total

    grid = radial + np.linspace(-math.pi, math.pi, 25, endpoint=False)
    start = float(grid[int(np.argmin([cost(b) for b in grid]))])
    step = 2.0 * math.pi / 25
    res = minimize_scalar(cost, bounds=(start - step, start + step), method="bounded",
                          options={"xatol": 1e-10})
    return float(wrap_angle(res.x))
