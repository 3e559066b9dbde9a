"""The hemisphere of eq. 13 (r = 25 mm), which the central strategy relies on."""

import numpy as np
import pytest

from studio.geometry import ImplicitSurface, load_preset

R = 25.0


@pytest.fixture(scope="module")
def hemi():
    return load_preset("hemisphere")


def _random_disc(n, rmax, seed=1):
    rng = np.random.default_rng(seed)
    r = rmax * np.sqrt(rng.uniform(0, 1, n))
    th = rng.uniform(0, 2 * np.pi, n)
    return r * np.cos(th), r * np.sin(th)


def test_is_implicit_in_mm(hemi):
    assert isinstance(hemi, ImplicitSurface)
    assert hemi.scale == 1.0
    assert hemi.name == "hemisphere"


def test_lift_matches_sqrt(hemi):
    y, z = _random_disc(5000, 0.999 * R)
    ref = np.sqrt(R**2 - y**2 - z**2)
    np.testing.assert_allclose(hemi.lift(y, z), ref, rtol=1e-12, atol=0)


def test_lift_near_rim_and_on_rim(hemi):
    rho = R * (1 - np.logspace(-12, -3, 40))
    th = np.linspace(0, 2 * np.pi, 40)
    y, z = rho * np.cos(th), rho * np.sin(th)
    ref = np.sqrt(R**2 - y**2 - z**2)
    # near the rim the problem itself is ill-conditioned: compare in mm
    np.testing.assert_allclose(hemi.lift(y, z), ref, rtol=0, atol=1e-12 * R * 100)
    assert hemi.lift(R, 0.0) == 0.0
    assert hemi.lift(0.0, -R) == 0.0
    assert np.isnan(hemi.lift(R * (1 + 1e-12), 0.0))
    assert np.isnan(hemi.lift(30.0, 30.0))


def test_lift_shapes(hemi):
    y = np.zeros((3, 4))
    assert hemi.lift(y, 0.0).shape == (3, 4)
    assert np.ndim(hemi.lift(0.0, 0.0)) == 0
    assert float(hemi.lift(0.0, 0.0)) == R


def test_normal_points_to_centre(hemi):
    y, z = _random_disc(2000, R * (1 - 1e-9))
    y = np.append(y, [R, 0.0, -R / np.sqrt(2)])
    z = np.append(z, [0.0, R, -R / np.sqrt(2)])
    p = hemi.points(y, z)
    n = hemi.normal(p)
    # points are computed, so compare with the exact normal of the computed point
    np.testing.assert_allclose(n, -p / np.linalg.norm(p, axis=1)[:, None], rtol=0, atol=1e-12)
    np.testing.assert_allclose(n, -p / R, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(hemi.normal(np.array([[R, 0, 0]])), [[-1.0, 0, 0]])
    np.testing.assert_allclose(hemi.normal(np.array([[0.0, 0.0, R]])), [[0, 0, -1.0]], atol=0)


def test_grad_and_hessian(hemi):
    p = hemi.points(*_random_disc(50, 20.0))
    np.testing.assert_allclose(hemi.grad(p), 2 * p, rtol=1e-14)
    np.testing.assert_allclose(hemi.hessian(p), np.broadcast_to(2 * np.eye(3), (50, 3, 3)))
    np.testing.assert_allclose(hemi.F(p), 0.0, atol=1e-11)


def test_rim_point_exact(hemi):
    for a in np.linspace(-np.pi, np.pi, 37):
        np.testing.assert_allclose(
            hemi.rim_point(a), R * np.array([np.cos(a), np.sin(a)]), rtol=0, atol=1e-12 * R
        )


def test_domain_is_the_circle(hemi):
    d = hemi.domain
    assert d.boundary.shape[1] == 2 and 300 <= len(d.boundary) <= 2000
    np.testing.assert_allclose(np.hypot(d.boundary[:, 0], d.boundary[:, 1]), R, rtol=1e-13)
    np.testing.assert_array_equal(d.center, [0.0, 0.0])
    assert d.area > 0  # counter-clockwise
    assert abs(d.area - np.pi * R**2) < 1e-3 * np.pi * R**2
    assert d.contains(np.array([0.0, 24.9, 25.1]), np.zeros(3)).tolist() == [True, True, False]


def test_symmetry(hemi):
    assert hemi.is_revolution()
    assert hemi.rotational_symmetry_order() == 64
