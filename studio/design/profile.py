"""The closed-form width profile of a planar ribbon (docs/width-profiles.md).

A ribbon that assembles in one plane (a straight meridian of a surface of
revolution) carries only its end loads. Its internal force is then the same
all along it, and by the symmetry about the joint it has no vertical part: a
horizontal thrust P. The moment balance of the part from an end to S gives

    EI(S) kappa(S) = M0 - P X(S),

kappa the signed curvature the ribbon must take (the target's normal
curvature, the precursor being flat), X the height above the substrate and
M0 the end moment. For a target meridian this fixes EI, hence the width
w = 12 EI / (E t^3), up to the two constants (M0, P): shape needs only their
ratio and a common scale, which the bounds of the width choose.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from studio.design.central import PROFILE_CONTROLS, WIDTH_MAX, CentralDesign
from studio.design.errors import DesignError
from studio.design.width import profile_positions, profile_width

#: elements of the fine target the closed form samples (the design's own mesh
#: is usually 60; the profile is a property of the target, not of the mesh)
FINE_ELEMENTS = 240
#: in-plane curvature (times Ls) and out-of-plane distance (fraction of Ls)
#: below which a ribbon counts as planar
PLANAR_TOL = 1e-3
#: the default number of control values of a moment profile
DEFAULT_CONTROLS = 8
#: the smallest end width (mm) a printed wedge's bonding face holds reliably
#: (our setting: the wedges of the paper are 5 mm blocks, their face ~1 mm wide
#: at the thin edge of the incline)
WEDGE_MIN_WIDTH = 1.0


@dataclass(frozen=True)
class MomentFit:
    """The closed form's choice for one ribbon (half, joint to end).

    ``u`` = |S - Ls/2| / (Ls/2) (dimensionless), ``width`` the ideal cut width
    (mm) after the bounds, ``full`` eq. 8's width (mm), ``kappa`` the target
    curvature (1/mm), ``X`` the height (mm), ``m0``, ``p`` the end moment and
    thrust per unit of the scale (dimensionless ratio M0 : P H, H the apex
    height), ``score`` the length-weighted curvature error the bounds leave
    (dimensionless).
    """

    u: np.ndarray
    width: np.ndarray
    full: np.ndarray
    kappa: np.ndarray
    X: np.ndarray
    m0: float
    p: float
    scale: float
    score: float

    @property
    def wbar(self) -> np.ndarray:
        """The ideal w-bar (dimensionless)."""
        return self.width / self.full


def planar_problem(target) -> str | None:
    """Why the target ribbon does not lie in one vertical plane, or None."""
    Ls = target.Ls
    k1 = float(np.max(np.abs(target.kappa1))) * Ls
    pts = np.asarray(target.points, dtype=float)
    chord = pts[-1] - pts[0]
    normal = np.cross([1.0, 0.0, 0.0], chord)
    size = float(np.linalg.norm(normal))
    off = 0.0 if size == 0.0 else float(np.max(np.abs((pts - pts[0]) @ normal))) / size / Ls
    if k1 < PLANAR_TOL and off < PLANAR_TOL:
        return None
    return (
        f"the moment width profile needs a planar ribbon (a straight meridian): this one "
        f"curves in plane (|K1| Ls up to {k1:.3g}) or leaves its plane by {off * Ls:.3g} mm; "
        "put the sample points on the line L-O (or leave points null)"
    )


def _half(values: np.ndarray) -> np.ndarray:
    """Mean of the two halves of node values, from the joint (first) to the end."""
    n = len(values) // 2
    return 0.5 * (values[n:] + values[n::-1])


def _scores(kappa, full, f, scales, min_width, dS) -> np.ndarray:
    """The turning-angle error (rad) the bounds leave, at each scale."""
    ideal = np.asarray(scales)[:, None] * f[None, :]
    w = np.clip(ideal, min_width, full[None, :])
    # the curvature the clipped width gives is kappa * (scale f / w)
    return np.sum(np.abs(kappa) * np.abs(1.0 - ideal / w) * dS, axis=1)


def moment_fit(design: CentralDesign, surface, min_width: float | None = None) -> MomentFit:
    """The closed form EI kappa = M0 - P X on the design's target ribbon.

    Chooses M0 : P and the scale to minimise the curvature error left by the
    bounds min_width <= w <= w_eq8 (mm), i.e. w-bar <= 1 and the minimum width
    (the design's own unless given); DesignError if the ribbon is not planar.
    """
    from studio.design.ribbons import build_ribbon0

    fine = dataclasses.replace(design, width_profile=None, widths=None,
                               elements=max(FINE_ELEMENTS, design.elements))
    target = build_ribbon0(fine, surface).target
    problem = planar_problem(target)
    if problem:
        raise DesignError(problem)
    wmin = design.min_width if min_width is None else float(min_width)
    X = _half(target.points[:, 0])
    kappa = _half(target.kappa2)
    full = _half(target.width)
    u = _half(np.abs(target.S - 0.5 * target.Ls)) / (0.5 * target.Ls)
    dS = np.full(u.shape, 0.5 * target.Ls / (len(u) - 1))
    dS[[0, -1]] *= 0.5
    H = float(np.max(np.abs(X))) or 1.0
    # M0 : P H on the unit circle; add the ratios whose moment vanishes where the
    # curvature changes sign (an inflection needs M = 0 exactly there)
    phis = list(np.linspace(0.0, 2.0 * math.pi, 721)[:-1])
    crossing = np.nonzero(np.sign(kappa[:-1]) * np.sign(kappa[1:]) < 0)[0]
    for i in crossing:
        t = kappa[i] / (kappa[i] - kappa[i + 1])
        xi = (X[i] + t * (X[i + 1] - X[i])) / H
        phis += [math.atan2(1.0, xi), math.atan2(-1.0, -xi)]
    # at a node where the curvature vanishes (an inflection, the drum's flat
    # apex) M / kappa is 0 / 0 or unbounded: read it off its neighbours
    zero = np.abs(kappa) < 1e-6 * float(np.max(np.abs(kappa)))
    if zero.all():
        raise DesignError("the moment width profile needs a curved ribbon: this target is "
                          "straight (kappa = 0), any width makes it")
    candidates = []
    for phi in phis:
        m0, p = math.cos(phi), math.sin(phi)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (m0 - p * X / H) / kappa
        f[zero] = np.interp(u[zero], u[~zero], f[~zero])
        if not np.any(f > 0.0):
            continue
        # the scales at which one node reaches w-bar = 1: a spike of f (kappa
        # near 0) must not set the scale for the whole ribbon
        reach = np.sort(full[f > 0.0] / f[f > 0.0])
        scales = np.unique(reach[np.linspace(0, len(reach) - 1, 48).astype(int)])
        scores = _scores(kappa, full, f, scales, wmin, dS)
        i = int(np.argmin(scores))
        candidates.append((float(scores[i]), m0, p, float(scales[i]), f))
    if not candidates:
        raise DesignError("the moment width profile found no end moment and thrust that "
                          "bend this ribbon its way anywhere")
    # many ratios may bend it exactly (the hemisphere: any P H < M0 (1 - rho_hold / R));
    # among those the widest, whose w-bar stays nearest 1, is the smoothest to follow
    # with a few controls and covers most of the surface with the thick layer
    turn = float(np.sum(np.abs(kappa) * dS))
    floor = min(c[0] for c in candidates) + 1e-3 * turn

    def spread(c):
        return float(np.mean(np.log(np.clip(c[3] * c[4], wmin, full) / full)))

    s, m0, p, scale, f = max((c for c in candidates if c[0] <= floor), key=spread)
    width = np.clip(scale * f, wmin, full)
    return MomentFit(u=u, width=width, full=full, kappa=kappa, X=X, m0=m0, p=p, scale=scale,
                     score=s)


def fit_controls(u, wbar, k: int) -> tuple[float, ...]:
    """k control values whose PCHIP (studio.design.width.profile_width) best
    follows w-bar(u) in the log (a relative width error is a relative
    curvature error), each in [0.01, 1]."""
    lo, hi = PROFILE_CONTROLS
    if isinstance(k, bool) or not isinstance(k, int) or not lo <= k <= hi:
        raise DesignError(f"the width profile's control count must be an integer in {lo}..{hi}, "
                          f"got {k!r}")
    u = np.asarray(u, float)
    target = np.log(np.clip(np.asarray(wbar, float), 1e-3, 1.0))
    start = np.interp(profile_positions(k), u, np.exp(target))
    lower = 0.01

    def residual(v):
        return np.log(_pchip(u, v)) - target

    sol = least_squares(residual, np.clip(start, lower, WIDTH_MAX), bounds=(lower, WIDTH_MAX),
                        xtol=1e-10, ftol=1e-10, max_nfev=200 * k)
    return tuple(float(v) for v in np.clip(sol.x, lower, WIDTH_MAX))


def _pchip(u, values) -> np.ndarray:
    # profile_width on a ribbon of length 2 centred at 1 reads u directly
    return profile_width(1.0 + np.asarray(u, float), 2.0, values)


def moment_profile(design: CentralDesign, surface, k: int = DEFAULT_CONTROLS) -> tuple[float, ...]:
    """The closed-form width profile: k control values of w-bar (joint to end,
    dimensionless) for the design on ``surface`` (the studio's button and
    ``--width-profile moment``). DesignError if the ribbon is not planar."""
    fit = moment_fit(design, surface)
    return fit_controls(fit.u, fit.wbar, k)


def manufacturing(build, max_strain: float | None = None) -> dict:
    """What the cut parts need, as JSON data: the narrowest cut width (mm) of
    the solved ribbons, the design's min_width (mm, null for a design without
    one), the largest fibre strain (dimensionless, when given) and, per bonded
    end, its width (mm) and whether it reaches WEDGE_MIN_WIDTH (mm)."""
    design = build.design
    ribbons = [build.ribbons[i] for i in build.solved]
    ends = []
    for r in ribbons:
        w = np.asarray(r.precursor.width, dtype=float)
        for e in r.ends:
            width = float(w[e.node])
            ends.append({"ribbon": int(r.index), "name": e.name, "width": width,
                         "wide_enough": bool(width >= WEDGE_MIN_WIDTH)})
    setting = getattr(design, "min_width", None)
    return {
        "min_width": float(min(np.min(r.precursor.width) for r in ribbons)),
        "min_width_setting": None if getattr(design, "width_profile", None) is None
        else float(setting),
        "width_profile": None if getattr(design, "width_profile", None) is None
        else list(design.width_profile),
        "max_strain": None if max_strain is None else float(max_strain),
        "wedge_min_width": WEDGE_MIN_WIDTH,
        "ends": ends,
    }


def manufacturing_lines(m: dict) -> list[str]:
    """The manufacturing report as summary lines."""
    setting = "" if m["min_width_setting"] is None else \
        f" (min_width {m['min_width_setting']:g} mm, clipped there)"
    lines = [f"narrowest cut width {m['min_width']:.3f} mm{setting}"]
    if m["max_strain"] is not None:
        lines.append(f"largest strain {100 * m['max_strain']:.4f} %")
    ends = m["ends"]
    narrow = [e for e in ends if not e["wide_enough"]]
    if not narrow and ends:
        # a framework has 16 ends: one line when none needs attention
        lines.append(f"bonded ends: all {len(ends)} wide enough for their wedges "
                     f"(>= {m['wedge_min_width']:g} mm; narrowest "
                     f"{min(e['width'] for e in ends):.3f} mm)")
    for e in narrow:
        lines.append(f"bonded end {e['name']} (ribbon {e['ribbon'] + 1}): width "
                     f"{e['width']:.3f} mm, TOO NARROW for its wedge "
                     f"(>= {m['wedge_min_width']:g} mm)")
    return lines
