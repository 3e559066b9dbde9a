"""Ribbon width: eq. 8 (the sector a ribbon covers) and the normalised width
variables of Sec. 2.5.1 (eq. 16)."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator, make_interp_spline

from studio.design.central import WIDTH_MAX, WIDTH_MIN
from studio.design.errors import DesignError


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


def profile_positions(k: int) -> np.ndarray:
    """The k control positions |S - Ls/2| / (Ls/2) = j / (k - 1), j = 0 (joint)
    .. k - 1 (bonded end) (dimensionless)."""
    return np.linspace(0.0, 1.0, int(k))


def profile_width(S, Ls: float, profile) -> np.ndarray:
    """w-bar(S) of a width profile (dimensionless): a PCHIP through the control
    values at evenly spaced |S - Ls/2| / (Ls/2) from the joint (first) to the
    bonded end (last), the same on both halves (S, Ls in mm).

    PCHIP is shape preserving: between two controls w-bar stays between them,
    so the bounds on the controls, (0, 1], bound the whole profile.
    """
    values = np.asarray(profile, dtype=float)
    u = np.clip(np.abs(np.asarray(S, dtype=float) - 0.5 * Ls) / (0.5 * Ls), 0.0, 1.0)
    return PchipInterpolator(profile_positions(len(values)), values)(u)


def profiled_width(full, S, Ls: float, profile, min_width: float) -> np.ndarray:
    """The cut width w(S) = max(w_eq8(S) w-bar(S), min_width) (mm) of a width
    profile, ``full`` being eq. 8's w_eq8 at S.

    Clipped, not refused: an optimizer's profile that dips below the minimum
    manufacturable width is cut at that width, so every profile is a design
    the laser can make (the report gives the width cut). Where the floor would
    pass eq. 8's own width the neighbours would overlap: that is refused
    (DesignError naming min_width).
    """
    full = np.asarray(full, dtype=float)
    k = int(np.argmin(full))
    if full[k] < min_width:
        raise DesignError(
            f"min_width {min_width:g} mm exceeds the full width of eq. 8 ({full[k]:.4g} mm at "
            f"S = {float(np.asarray(S)[k]):.4g} mm): the ribbons would overlap; lower min_width"
        )
    return np.maximum(full * profile_width(S, Ls, profile), min_width)
