"""The target ribbon: centroid, section frames, twist and curvatures at the
nodes S_k = k Ls / N (paper eqs. 2-8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from studio.design.centroid import CentroidLine, local_geometry
from studio.design.width import full_width

#: below this curvature (times Ls) the Frenet normal e1* is undefined (NaN)
FRENET_TINY = 1e-9


@dataclass(frozen=True)
class TargetRibbon:
    """A ribbon cut from the target surface, sampled at its N + 1 nodes.

    e1 is the surface normal (eq. 3), e3 the unit tangent (from L to R), e2 =
    e3 x e1. e1_star is the Frenet normal r''/|r''| (eq. 2), NaN rows where
    kappa1_star * Ls < 1e-9. theta (eq. 4) is the angle from e1* to e1 about
    e3 (right-hand rule), atan2(kappa1, kappa2), so it needs no Frenet frame;
    it lies in (-pi, pi] and is 0 where the curvature vanishes (the drum's flat
    apex). kappa1 = -e3' . e2 = kappa1_star sin theta (eq. 7), the in-plane
    curvature the flat ribbon keeps; kappa2 =
    e3' . e1 the normal curvature. width is eq. 8 (mm).
    """

    S: np.ndarray  # (N+1,) mm
    points: np.ndarray  # (N+1, 3) mm
    e1: np.ndarray  # (N+1, 3)
    e2: np.ndarray  # (N+1, 3)
    e3: np.ndarray  # (N+1, 3)
    e1_star: np.ndarray  # (N+1, 3), NaN where undefined
    theta: np.ndarray  # (N+1,) rad
    kappa1: np.ndarray  # (N+1,) 1/mm
    kappa1_star: np.ndarray  # (N+1,) 1/mm
    kappa2: np.ndarray  # (N+1,) 1/mm
    width: np.ndarray  # (N+1,) mm
    Ls: float  # mm

    @property
    def n_elements(self) -> int:
        return len(self.S) - 1


def state_width(line: CentroidLine, S, states, rho_hold: float, n: int, a: float) -> np.ndarray:
    """Eq. 8 width (mm) at arc lengths S (mm) with ODE ``states`` (m, 5) there."""
    rho = np.hypot(*(line.path.evaluate(states[:, 0])[0] - line.start_yz).T)
    return full_width(rho, S, line.length, rho_hold, n, a)


def hold_radius(line: CentroidLine, a: float) -> float:
    """rho (mm) at S = Ls/2 - a Ls, where eq. 8 starts holding the width."""
    u = line.state([(0.5 - a) * line.length])[0, 0]
    return float(np.hypot(*(line.path.evaluate([u])[0][0] - line.start_yz)))


def target_ribbon(
    line: CentroidLine, S, states, n_ribbons: int, central_fraction: float,
    rho_hold: float | None = None,
) -> TargetRibbon:
    """The target at nodes S (mm) of the integrated centroid ``line``, whose ODE
    ``states`` (m, 5) at S are given (one dense evaluation serves every use);
    ``rho_hold`` is ``hold_radius(line, central_fraction)`` if the caller has it."""
    S = np.asarray(S, dtype=float)
    Ls = line.length
    g = local_geometry(line.field, line.path, states[:, 0], states[:, 1])
    acc = g.acceleration
    kstar = np.hypot(g.kappa1, g.kappa2)
    with np.errstate(invalid="ignore", divide="ignore"):
        e1_star = acc / kstar[:, None]
    flat = kstar * Ls < FRENET_TINY
    e1_star[flat] = np.nan
    theta = np.where(flat, 0.0, np.arctan2(g.kappa1, g.kappa2))
    # e1* opposite to e1 (a concave stretch, the sinusoid's outer ring) is pi,
    # whatever sign the rounding gave kappa1
    theta = np.where(theta < -np.pi + 1e-9, theta + 2.0 * np.pi, theta)
    if rho_hold is None:
        rho_hold = hold_radius(line, central_fraction)
    width = state_width(line, S, states, rho_hold, n_ribbons, central_fraction)
    return TargetRibbon(
        S=S,
        points=g.points,
        e1=g.e1,
        e2=g.e2,
        e3=g.e3,
        e1_star=e1_star,
        theta=theta,
        kappa1=g.kappa1,
        kappa1_star=kstar,
        kappa2=g.kappa2,
        width=width,
        Ls=Ls,
    )
