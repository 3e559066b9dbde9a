"""Smooth outline edges as polylines with a bounded chord error.

A ribbon edge comes as sample points. The cutter wants a polyline whose
segments stay within a tolerance (default 1 um) of the smooth edge: we run an
interpolating cubic spline through the samples (split at real corners, where a
spline would ring) and place vertices with spacing sqrt(8 tol / kappa) from the
local curvature kappa, the spacing at which an arc's sagitta is tol / 10.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

#: default chord tolerance, mm (1 um)
CHORD_TOL = 1e-3
#: longest segment even on a straight edge, mm (keeps the unions well conditioned)
MAX_SEGMENT = 2.0
#: the sagitta vertices are spaced for is the tolerance divided by this
SAGITTA_SHARE = 10.0


def _dedupe(points: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1) > eps
    return points[keep]


def corner_indices(points: np.ndarray, min_turn: float = np.radians(1.0)) -> list[int]:
    """Interior vertices where the polyline turns much more than at its neighbours.

    A smooth curve sampled finely turns a little at every vertex; a corner (a
    kink in the width profile, the joint between an edge and an end cap) turns
    much more than the vertices around it.
    """
    if len(points) < 3:
        return []
    d = np.diff(points, axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(a) + np.pi) % (2 * np.pi) - np.pi)  # at vertices 1..n-2
    out = []
    for j, tj in enumerate(turn):
        prev = turn[j - 1] if j > 0 else 0.0
        nxt = turn[j + 1] if j + 1 < len(turn) else 0.0
        if tj > min_turn and tj > 3.0 * max(prev, nxt):
            out.append(j + 1)
    return out


def _resample_smooth(
    points: np.ndarray, tol: float, max_segment: float, balance: bool
) -> np.ndarray:
    """Resample one corner-free piece through its points (endpoints kept exactly)."""
    if len(points) == 2:
        n = max(1, int(np.ceil(np.linalg.norm(points[1] - points[0]) / max_segment)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        return points[0] + t * (points[1] - points[0])
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    bc = "not-a-knot" if len(points) > 3 else "natural"
    spl = CubicSpline(u, points, axis=0, bc_type=bc)
    # curvature on a fine grid: 16 samples per input interval
    uu = np.unique(np.concatenate([np.linspace(u[i], u[i + 1], 17) for i in range(len(u) - 1)]))
    d1 = spl(uu, 1)
    d2 = spl(uu, 2)
    speed = np.linalg.norm(d1, axis=1)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(speed, 1e-12) ** 3
    # allowed segment length (arc length); spline parameter ~ arc length (chord param.).
    # The sagitta aimed at is tol / SAGITTA_SHARE, well inside tol, so that the
    # polygon's area and length converge too (1e-6 relative on a ribbon).
    sag = tol / SAGITTA_SHARE
    seg = np.minimum(np.sqrt(8.0 * sag / np.maximum(kappa, 1e-12)), max_segment)
    density = speed / seg  # segments per unit parameter
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(uu))])
    # 30 % more vertices than the bare estimate covers the curvature varying in a segment
    n = max(1, int(np.ceil(1.3 * cum[-1])))
    targets = np.linspace(0.0, cum[-1], n + 1)
    un = np.interp(targets, cum, uu)
    un[0], un[-1] = u[0], u[-1]
    out = spl(un)
    if balance and len(out) > 2:
        # Chords of a convex arc cut inside it by 2/3 of their sagitta on average;
        # moving each interior vertex outwards by that much makes the polygon's
        # area error vanish to leading order and lowers the largest deviation
        # from the sagitta s to 2 s / 3.
        d1n, d2n = spl(un, 1), spl(un, 2)
        sp = np.linalg.norm(d1n, axis=1)
        tang = d1n / sp[:, None]
        acc = d2n / sp[:, None] ** 2
        kvec = acc - np.sum(acc * tang, axis=1)[:, None] * tang  # curvature vector
        c = np.linalg.norm(np.diff(out, axis=0), axis=1)
        c2 = 0.5 * (c[:-1] ** 2 + c[1:] ** 2)
        out[1:-1] -= (2.0 / 3.0) * kvec[1:-1] * (c2 / 8.0)[:, None]
    out[0], out[-1] = points[0], points[-1]
    return out


def resample_edge(
    points: np.ndarray,
    tol: float = CHORD_TOL,
    max_segment: float = MAX_SEGMENT,
    balance: bool = True,
) -> np.ndarray:
    """An open edge through ``points`` (k, 2) resampled to chord error below ``tol`` (mm).

    The first and last points are kept; real corners are kept as vertices. With
    ``balance`` the interior vertices sit slightly off the curve so that the
    chords enclose the curve's own area (for cut outlines); without, vertices
    lie on the curve (for lines whose length matters: use a small ``tol``).
    """
    pts = _dedupe(np.asarray(points, dtype=float))
    if len(pts) < 2:
        return pts
    cuts = [0, *corner_indices(pts), len(pts) - 1]
    pieces: list[np.ndarray] = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        piece = _resample_smooth(pts[a : b + 1], tol, max_segment, balance)
        pieces.append(piece if not pieces else piece[1:])
    return np.vstack(pieces)


def polyline_length(points: np.ndarray, closed: bool = False) -> float:
    """Length of a polyline (mm)."""
    p = np.asarray(points, dtype=float)
    if closed:
        p = np.vstack([p, p[:1]])
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
