"""Ribbon width: eq. 8 (the sector a ribbon covers) and the normalised width
variables of Sec. 2.5.1 (eq. 16)."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_interp_spline

from studio.design.central import WIDTH_MAX, WIDTH_MIN


def full_width(rho, S, Ls: float, rho_hold: float, n: int, a: float) -> np.ndarray:
    """Eq. 8: w = pi rho / n (mm), held at pi rho_hold / n where |S - Ls/2| < a Ls.

    ``rho`` (mm) is the distance of the centroid's projection from O at arc
    lengths ``S`` (mm); ``rho_hold`` is that distance at S = Ls/2 - a Ls, so the
    centre is uniform and the ribbons stay connected there.
    """
    rho = np.asarray(rho, dtype=float)
    S = np.asarray(S, dtype=float)
    w = np.pi * rho / n
    return np.where(np.abs(S - 0.5 * Ls) < a * Ls, np.pi * rho_hold / n, w)


def normalised_width(S, Ls: float, widths: tuple[float, float] | None) -> np.ndarray:
    """w-bar(S): a cubic through (w1, w2, 1, w2, w1) at S = 0, Ls/4, Ls/2, 3Ls/4, Ls,
    clipped to [0.05, 1]; ones when ``widths`` is None (dimensionless)."""
    S = np.asarray(S, dtype=float)
    if widths is None:
        return np.ones_like(S)
    w1, w2 = widths
    spline = make_interp_spline(
        np.array([0.0, 0.25, 0.5, 0.75, 1.0]) * Ls, np.array([w1, w2, 1.0, w2, w1]), k=3
    )
    return np.clip(spline(S), WIDTH_MIN, WIDTH_MAX)
