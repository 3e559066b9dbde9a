"""Analytic validation models (beam-benchmarks.md), shared by the tests and
``studio bench solve``. Units mm, N, MPa, rad.
"""

from __future__ import annotations

import numpy as np

from studio.mechanics.model import FrameModel, Support, rectangle_section

POLYIMIDE_E = 2500.0  # MPa
POLYIMIDE_NU = 0.34


def _chain(n: int) -> np.ndarray:
    return np.column_stack([np.arange(n), np.arange(1, n + 1)]).astype(np.int64)


def hemisphere_ribbon(n: int, r: float = 25.0, tapered: bool = True, a: float = 0.05,
                      width_scale: float = 1.0, end_scale: float = 1.0,
                      uniform_width: float | None = None) -> FrameModel:
    """The hemisphere's straight-projection ribbon (case G and its tapered form).

    Flat ribbon of length Ls = pi r along Z centred at O on the plane X = 0,
    e1 = +X. Width w(S) = pi rho(S)/8, rho = r |cos(S/r)|, evaluated at element
    midpoints and held at its value at S = Ls/2 - a Ls within |S - Ls/2| < a Ls
    (tapered), or uniform. t = Ls/900. Both ends are clamped, moved to
    Z = -/+ r (times end_scale) and rotated by +/- 90 deg about Y so both point
    out of the plane (+X). width_scale and end_scale perturb the design (the
    benchmark's warm-start case).
    """
    Ls = np.pi * r
    S = np.linspace(0.0, Ls, n + 1)
    X = np.column_stack([np.zeros(n + 1), np.zeros(n + 1), S - Ls / 2])
    Sm = 0.5 * (S[:-1] + S[1:])
    if tapered:
        inner = np.abs(Sm - Ls / 2) < a * Ls
        Sc = np.where(inner, Ls / 2 - a * Ls, Sm)
        w = np.pi * r * np.abs(np.cos(Sc / r)) / 8.0
    else:
        w = np.full(n, np.pi * r / 8.0 if uniform_width is None else uniform_width)
    w = w * width_scale
    sec = rectangle_section(w, Ls / 900.0, POLYIMIDE_E, POLYIMIDE_NU)
    shift = (Ls / 2 - r * end_scale)
    sup = (
        Support(0, np.array([0.0, 0.0, shift]), np.array([0.0, np.pi / 2, 0.0])),
        Support(n, np.array([0.0, 0.0, -shift]), np.array([0.0, -np.pi / 2, 0.0])),
    )
    return FrameModel(nodes=X, elements=_chain(n), e1=np.tile([1.0, 0.0, 0.0], (n, 1)),
                      supports=sup, **sec)


def elastica(n: int, shortening: float, L: float = 100.0, w: float = 5.0,
             t: float = 0.1) -> FrameModel:
    """Case B: flat strip on X = 0 along Z, both ends clamped, the end at
    Z = L moved by shortening * L towards the other, no end rotation."""
    X = np.column_stack([np.zeros(n + 1), np.zeros(n + 1), np.linspace(0.0, L, n + 1)])
    sec = rectangle_section(np.full(n, w), t, POLYIMIDE_E, POLYIMIDE_NU)
    sup = (Support(0), Support(n, np.array([0.0, 0.0, -shortening * L])))
    return FrameModel(nodes=X, elements=_chain(n), e1=np.tile([1.0, 0.0, 0.0], (n, 1)),
                      supports=sup, **sec)


def star_frame(k: int = 16, n: int = 30, r: float = 25.0, a: float = 0.05,
               curve: float = 0.0) -> FrameModel:
    """k arms of n elements sharing one rigid joint node O (node 0), each the
    half of hemisphere_ribbon(2 n) from O to a rim end: the ribbon framework
    of the caged strategy without its geometry (arm j along the angle
    2 pi j / k in the plane X = 0, e1 = +X, width tapered towards O, held
    within a Ls of it). Each tip is clamped, moved radially to distance r
    from O and turned by 90 deg to point out of the plane (+X), as a bonded
    end. curve: in-plane bending of the arms, the tip offset sideways by
    curve times the arm length (0: straight), for a star without mirror
    symmetry.
    """
    Ls = np.pi * r
    L = Ls / 2
    s = np.linspace(0.0, L, n + 1)  # arc length from O
    Sm = 0.5 * (s[:-1] + s[1:])
    Sc = np.minimum(L - Sm, L - a * Ls)  # from the rim, held near O as in the ribbon
    w_arm = np.pi * r * np.abs(np.cos(Sc / r)) / 8.0
    nodes = [np.zeros((1, 3))]
    elements, sup = [], []
    for j in range(k):
        phi = 2.0 * np.pi * j / k
        d = np.array([0.0, np.cos(phi), np.sin(phi)])
        side = np.array([0.0, -np.sin(phi), np.cos(phi)])
        pts = s[1:, None] * d + (curve * s[1:] ** 2 / L)[:, None] * side
        first = 1 + j * n
        nodes.append(pts)
        idx = np.concatenate([[0], first + np.arange(n)])
        elements.append(np.column_stack([idx[:-1], idx[1:]]))
        tangent = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
        radial = pts[-1] / np.linalg.norm(pts[-1])
        sup.append(Support(first + n - 1, -(np.linalg.norm(pts[-1]) - r) * radial,
                           0.5 * np.pi * np.cross(-tangent, [1.0, 0.0, 0.0])))
    el = np.concatenate(elements).astype(np.int64)
    sec = rectangle_section(np.tile(w_arm, k), Ls / 900.0, POLYIMIDE_E, POLYIMIDE_NU)
    return FrameModel(nodes=np.concatenate(nodes), elements=el,
                      e1=np.tile([1.0, 0.0, 0.0], (el.shape[0], 1)), supports=tuple(sup), **sec)
