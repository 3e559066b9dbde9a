"""Shape errors of an assembled ribbon against its target (paper eqs. 9-12).

Readings we take (docs/errors.md says why):
- Everything is compared at the same arc-length coordinates S_k: the nodes of
  the flat precursor, which an inextensible ribbon carries to the same S.
- delta_C (eq. 9) is normalised by the spread of the target about the point
  C_centroid (the centre O of the strategy, on the platform X = 0).
- delta_e3 and delta_e1 (eq. 10) are normalised by the norm of the *target*
  unit vectors (sqrt(m)); the printed e3 denominator mixes e3 and e1, which we
  read as a typo.
- e1 in delta_e1 is the section normal (the target surface normal; the
  assembled section's e1 from the nodal triads), not the Frenet normal: the
  Frenet normal is undefined where the centroid is straight (kappa* -> 0) and
  flips at inflections, while the section frame exists everywhere and equals
  the Frenet frame rotated by theta, so matching e1 and e3 matches the twist.
- delta_theta (eq. 11) divides by sum |theta_target| (theta is signed and odd
  about the midpoint of a central ribbon, so the plain sum is ~0), over the
  nodes where the target's kappa* is well defined. Angles are compared modulo
  pi: the Frenet normal flips through an inflection, so theta jumps by pi
  where the section does not turn at all. NaN for an untwisted target (theta
  = 0 mod pi everywhere, e.g. a meridian).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: max |theta_target mod pi| (rad) below which delta_theta is undefined (NaN)
UNTWISTED = 1e-3

#: the paper's weights for delta_C, delta_e3, delta_e1 (eq. 12)
PAPER_WEIGHTS = (0.5, 0.25, 0.25)


@dataclass(frozen=True)
class ShapeErrors:
    """Relative errors (fractions, not %) of one ribbon or their mean."""

    delta: float  # weighted, eq. 12
    delta_C: float  # centroid coordinates, eq. 9
    delta_e3: float  # tangent, eq. 10
    delta_e1: float  # section normal, eq. 10 (our reading)
    delta_theta: float  # torsional angle, eq. 11 (diagnostic, not in delta)

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def _mod_pi(a: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to [-pi/2, pi/2): theta up to the Frenet normal's sign."""
    return (np.asarray(a) + 0.5 * np.pi) % np.pi - 0.5 * np.pi


def _rel(diff: np.ndarray, ref: np.ndarray) -> float:
    den = float(np.linalg.norm(ref))
    if den == 0.0:
        raise ValueError("reference of a relative error is zero")
    return float(np.linalg.norm(diff)) / den


def torsion_angle(e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, S: np.ndarray) -> tuple:
    """Signed torsional angle theta (rad, eq. 4) and kappa* (1/mm) along a framed curve.

    theta = atan2(kappa1, kappa2) with kappa1 = -e3'.e2 and kappa2 = e3'.e1,
    which equals the angle from the Frenet normal to e1 without forming the
    Frenet frame; e3' by second-order finite differences in S.
    """
    de3 = np.gradient(e3, S, axis=0, edge_order=2)
    k1 = -np.einsum("ij,ij->i", de3, e2)
    k2 = np.einsum("ij,ij->i", de3, e1)
    return np.arctan2(k1, k2), np.hypot(k1, k2)


def shape_errors(
    S: np.ndarray,
    target_points: np.ndarray,
    target_e1: np.ndarray,
    target_e3: np.ndarray,
    points: np.ndarray,
    e1: np.ndarray,
    e3: np.ndarray,
    center: np.ndarray,
    weights: tuple[float, float, float] = PAPER_WEIGHTS,
    target_theta: np.ndarray | None = None,
    target_kappa_star: np.ndarray | None = None,
) -> ShapeErrors:
    """Errors of an assembled ribbon (points, section frames e1/e3 at nodes S, mm)
    against the target at the same S. ``center`` is C_centroid (3,), mm."""
    target_points = np.asarray(target_points, float)
    points = np.asarray(points, float)
    if points.shape != target_points.shape:
        raise ValueError(
            f"assembled shape has {points.shape[0]} nodes, target {target_points.shape[0]}"
        )
    d_c = _rel(points - target_points, target_points - np.asarray(center, float))
    d_3 = _rel(e3 - target_e3, target_e3)
    d_1 = _rel(e1 - target_e1, target_e1)
    d_t = float("nan")
    if target_theta is not None:
        e2 = np.cross(e3, e1)
        theta, _ = torsion_angle(e1, e2, e3, np.asarray(S, float))
        ok = np.ones(len(S), bool)
        if target_kappa_star is not None:
            ks = np.asarray(target_kappa_star, float)
            ok = ks > 1e-3 * np.nanmax(ks)
        ok &= np.isfinite(target_theta)
        th_t = _mod_pi(np.asarray(target_theta, float)[ok])
        # an untwisted target (a meridian: theta = 0 or pi up to round-off)
        # leaves eq. 11 undefined rather than a ratio of round-off noise
        if th_t.size and np.max(np.abs(th_t)) > UNTWISTED:
            d_t = float(np.sum(np.abs(_mod_pi(theta[ok] - np.asarray(target_theta)[ok]))))
            d_t /= float(np.sum(np.abs(th_t)))
    wc, w3, w1 = weights
    return ShapeErrors(wc * d_c + w3 * d_3 + w1 * d_1, d_c, d_3, d_1, d_t)


def mean_errors(items: list[ShapeErrors]) -> ShapeErrors:
    """Mean over ribbons (eq. 21 for frames of unequal ribbons)."""
    if not items:
        raise ValueError("no ribbons to average")
    arr = np.array([[e.delta, e.delta_C, e.delta_e3, e.delta_e1, e.delta_theta] for e in items])
    # delta_theta may be undefined on every ribbon (straight centroids): keep NaN, no warning
    finite = np.isfinite(arr)
    sums = np.where(finite, arr, 0.0).sum(axis=0)
    counts = finite.sum(axis=0)
    means = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return ShapeErrors(*(float(v) for v in means))
