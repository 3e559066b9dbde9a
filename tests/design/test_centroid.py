"""The centroid line on the hemisphere against analytic geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from studio.design.centroid import (
    _ScalarRhs,
    integrate_centroid,
    local_geometry,
    projection_path,
)

R = 25.0
STRAIGHT = [(0, -R), (0, -R / 2), (0, 0), (0, R / 2), (0, R)]
CURVED = [(0, -R), (6.0, -12.5), (0, 0), (-6.0, 12.5), (0, R)]
# not centrosymmetric, so that the total geodesic curvature does not vanish
LOPSIDED = [(0, -R), (6.0, -12.5), (0, 0), (3.0, 12.5), (0, R)]


@pytest.fixture(scope="module")
def straight(sphere):
    return integrate_centroid(sphere, projection_path(STRAIGHT), 2)


@pytest.fixture(scope="module")
def curved(sphere):
    return integrate_centroid(sphere, projection_path(CURVED), 2)


def test_straight_length_is_half_great_circle(straight):
    assert straight.length == pytest.approx(math.pi * R, rel=1e-9)


def test_straight_centroid_is_great_semicircle(straight):
    S = np.linspace(0.0, straight.length, 241)
    P = straight.geometry(S).points
    assert np.max(np.abs(P[:, 0] - R * np.sin(S / R))) < 1e-9 * R
    assert np.max(np.abs(P[:, 1])) < 1e-9 * R
    assert np.max(np.abs(P[:, 2] + R * np.cos(S / R))) < 1e-9 * R


def test_straight_curvatures(straight):
    g = straight.geometry(np.linspace(0.0, straight.length, 61))
    assert np.max(np.abs(g.kappa1)) < 1e-7 / R
    # a great circle: normal curvature 1/r along the inward normal
    assert np.max(np.abs(g.kappa2 - 1.0 / R)) < 1e-9 / R


def test_normal_is_sphere_normal_and_frames_orthonormal(curved):
    g = curved.geometry(np.linspace(0.0, curved.length, 61))
    analytic = -g.points / R
    assert np.max(np.abs(g.e1 - analytic)) < 1e-9
    F = np.stack([g.e1, g.e2, g.e3], axis=1)  # rows e1, e2, e3
    gram = np.einsum("kij,klj->kil", F, F)
    assert np.max(np.abs(gram - np.eye(3))) < 1e-12
    assert np.allclose(np.linalg.det(F), 1.0, atol=1e-12)


def test_total_geodesic_curvature_gauss_bonnet(sphere):
    """Gauss-Bonnet on the part of the sphere left of the curve (bounded by the
    curve and the geodesic rim, right angles at L and R) gives
    int kappa1 dS = (1/r) int (Y Z' - Z Y') / (r + X) dS; only first
    derivatives enter the right-hand side."""
    line = integrate_centroid(sphere, projection_path(LOPSIDED), 2)
    lhs = rhs = 0.0
    # the projection's spline has a knot at O: integrate each smooth half alone
    for a, b in ((0.0, line.start_S), (line.start_S, line.length)):
        S = np.linspace(a, b, 2001)
        g = line.geometry(S)
        X, Y, Z = g.points.T
        dY, dZ = g.e3[:, 1], g.e3[:, 2]
        rhs += np.sum(_simpson_weights(S) * (Y * dZ - Z * dY) / (R + X)) / R
        lhs += np.sum(_simpson_weights(S) * g.kappa1)
    assert abs(lhs) > 0.05  # the test means something
    assert lhs == pytest.approx(rhs, rel=1e-8, abs=1e-10)


def test_curved_geodesic_curvature_finite_differences(curved):
    """kappa1 = (r' x r'') . n from differences of the dense positions."""
    S = np.linspace(2.0, curved.length - 2.0, 25)
    h = 0.02
    P = [curved.geometry(S + k * h).points for k in (-2, -1, 0, 1, 2)]
    d1 = (P[0] - 8 * P[1] + 8 * P[3] - P[4]) / (12 * h)
    d2 = (-P[0] + 16 * P[1] - 30 * P[2] + 16 * P[3] - P[4]) / (12 * h * h)
    n = -P[2] / R
    kg = np.einsum("ij,ij->i", np.cross(d1, d2), n)
    k1 = curved.geometry(S).kappa1
    assert np.max(np.abs(kg - k1)) < 1e-5 / R


def test_central_symmetry_and_one_sided_integration(sphere, curved):
    S = np.linspace(0.0, curved.length, 61)
    k1 = curved.geometry(S).kappa1
    assert np.max(np.abs(k1 + k1[::-1])) < 1e-8 / R
    half = integrate_centroid(sphere, projection_path(CURVED), 2, symmetric=True)
    assert half.length == pytest.approx(curved.length, rel=1e-10)
    assert np.allclose(half.state(S), curved.state(S), atol=1e-7, rtol=0)


def test_scalar_rhs_matches_vectorised_geometry(sphere, curved):
    rhs = _ScalarRhs(curved.field, curved.path)
    for s in (1.0, 20.0, 41.0, 70.0):
        y = curved.state([s])[0]
        g = local_geometry(curved.field, curved.path, y[:1], y[1:2])
        f = rhs(0.0, y)
        assert f[0] == pytest.approx(g.du_dS[0], rel=1e-12, abs=1e-14)
        assert f[1] == pytest.approx(g.e3[0, 0], rel=1e-12, abs=1e-14)
        assert f[2] == pytest.approx(-g.kappa1[0], rel=1e-10, abs=1e-14)


def _simpson_weights(S):
    n = len(S) - 1
    assert n % 2 == 0
    h = (S[-1] - S[0]) / n
    w = np.ones(n + 1)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w * h / 3.0
