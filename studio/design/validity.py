"""Which centroid projections make a ribbon: inside D, no cusp, no self-crossing.

The optimizer must never solve garbage: ``check_points`` lists the problems of
a projection, ``repair_points`` pulls sample points back into D.
"""

from __future__ import annotations

import math

import numpy as np

from studio.design.centroid import ProjectionPath, projection_path
from studio.design.errors import DesignError
from studio.design.surfaces import rim_points

#: dense samples of the projection for the checks
_SAMPLES = 96
#: largest turn between consecutive dense chords before we call it a cusp (rad)
_MAX_TURN = math.radians(60.0)


def _liftable(surface, y, z) -> np.ndarray:
    """Where the surface lifts (y, z) (bool): its own cheaper test if it has one."""
    test = getattr(surface, "liftable", None)
    if callable(test):
        return np.asarray(test(y, z), dtype=bool)
    return np.isfinite(np.asarray(surface.lift(y, z), dtype=float))


def _inside(surface, pts: np.ndarray) -> np.ndarray:
    """Inside D: the surface lifts the point and D's boundary polyline contains it."""
    contains = np.asarray(surface.domain.contains(pts[:, 0], pts[:, 1]), dtype=bool)
    return _liftable(surface, pts[:, 0], pts[:, 1]) & contains


def _orient(o, u, w):
    return (u[:, 0] - o[:, 0]) * (w[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (w[:, 0] - o[:, 0])


def proper_crossings(a, b, c, d, tol: float) -> np.ndarray:
    """Which segments a-b cross segments c-d (rows of (m, 2) arrays, mm) at an
    interior point of both; ``tol`` (mm^2) keeps touching and collinear
    segments out."""
    return ((_orient(a, b, c) * _orient(a, b, d) < -tol)
            & (_orient(c, d, a) * _orient(c, d, b) < -tol))


def _segments_cross(p: np.ndarray) -> bool:
    """Whether a polyline (M, 2) crosses itself (non-adjacent segments intersect).

    Only pairs from different monotone runs are tested: along a run the
    coordinate on the end-to-end chord strictly increases (or decreases), so
    two non-adjacent segments of one run have disjoint ranges of it and
    cannot cross; a smooth ribbon's projection is usually one run."""
    a, b = p[:-1], p[1:]
    chord = p[-1] - p[0]
    if not np.any(chord):
        chord = np.array([1.0, 0.0])
    step = np.sign((b - a) @ chord)
    run = np.concatenate([[0], np.cumsum((step[1:] != step[:-1]) | (step[1:] == 0))])
    if run[-1] == 0 and step[0] != 0:
        return False
    i, j = np.triu_indices(len(a), k=2)
    other = (run[i] != run[j]) | (step[i] == 0)
    i, j = i[other], j[other]
    scale = float(np.max(np.hypot(*(b - a).T))) ** 2
    return bool(np.any(proper_crossings(a[i], b[i], a[j], b[j], 1e-12 * scale)))


def path_problems(surface, path: ProjectionPath, inside=None) -> list[str]:
    """Problems of a projection path whose sample points are already known
    inside D; ``inside`` is ``_inside`` of its dense samples, if known."""
    problems = []
    u = np.linspace(0.0, path.length, _SAMPLES + 1)
    p, dp, _ = path.evaluate(u)
    if inside is None:
        inside = _inside(surface, p[1:-1])
    if not np.all(inside):
        problems.append("centroid line leaves D between its sample points")
    speed = np.hypot(*dp.T)
    chords = np.diff(p, axis=0)
    clen = np.hypot(*chords.T)
    cosang = np.einsum("ij,ij->i", chords[1:], chords[:-1]) / (clen[1:] * clen[:-1])
    # chord-length parameter: the speed is ~1 along a healthy curve
    if speed.min() < 1e-2 or np.any(
        cosang < math.cos(_MAX_TURN)
    ):
        problems.append("centroid line has a cusp or turns back on itself")
    elif _segments_cross(p):
        problems.append("centroid line crosses itself")
    return problems


def check_points(surface, sequence: np.ndarray, names: list[str]) -> list[str]:
    """Problems of the projection through ``sequence`` (P, 2) mm; ``names`` label
    the points checked for lying inside D (None entries are not checked)."""
    seq = np.asarray(sequence, dtype=float)
    problems = []
    checked = [k for k, name in enumerate(names) if name is not None]
    path, path_error = None, None
    try:
        path = projection_path(seq)
    except DesignError as exc:
        path_error = str(exc)
    except (ValueError, np.linalg.LinAlgError):
        pass  # non-finite points: they are reported outside D below
    # the sample points and the path's dense samples in one query of the
    # surface (pointwise, so the verdicts of two; ~0.4 ms a query)
    dense = None if path is None else path.evaluate(
        np.linspace(0.0, path.length, _SAMPLES + 1))[0][1:-1]
    both = _inside(surface, seq[checked] if dense is None else
                   np.concatenate([seq[checked], dense]))
    inside = dict(zip(checked, both[:len(checked)], strict=True))
    for k, name in enumerate(names):
        if name is not None and not inside[k]:
            problems.append(f"sample point {name} ({seq[k, 0]:g}, {seq[k, 1]:g}) lies outside D")
    if problems:
        return problems
    if path is None:
        if path_error is None:  # the points were inside yet gave no path: as before
            projection_path(seq)
        return [path_error]
    return path_problems(surface, path, both[len(checked):])


def repair_points(points, surface, margin: float = 0.02) -> tuple[tuple[float, float], ...]:
    """Sample points (y, z) mm pulled radially into D, to (1 - margin) of the rim
    distance along their ray from the centre; points inside stay put."""
    center = np.asarray(surface.domain.center, dtype=float)
    d = np.asarray(points, dtype=float).reshape(-1, 2) - center
    rho = np.hypot(d[:, 0], d[:, 1])
    rim = rim_points(surface, np.arctan2(d[:, 1], d[:, 0])) - center
    limit = (1.0 - margin) * np.hypot(rim[:, 0], rim[:, 1])
    scale = np.where(rho > limit, limit / np.where(rho > 0.0, rho, 1.0), 1.0)
    fixed = center + d * scale[:, None]
    return tuple((float(y), float(z)) for y, z in fixed)
