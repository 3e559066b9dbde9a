"""The collocation solver against the Runge-Kutta integration of the same line."""

from __future__ import annotations

import numpy as np
import pytest

from studio.design.central import CentralDesign, sample_sequence
from studio.design.centroid import integrate_centroid, projection_path
from studio.design.errors import DesignError
from studio.design.spectral import _block_solve, _lobatto
from studio.design.surfaces import resolve_surface


def test_lobatto_differentiation_is_exact_for_polynomials():
    sigma, D = _lobatto(12)
    assert sigma[0] == 0.0 and sigma[-1] == pytest.approx(1.0)
    assert np.allclose(D @ sigma**7, 7 * sigma**6, atol=1e-11)


def test_block_elimination_solves_the_newton_system():
    rng = np.random.default_rng(3)
    m = 7
    P, T = rng.normal(size=(m, m)) + 5 * np.eye(m), rng.normal(size=(m, m)) + 5 * np.eye(m)
    q, rr = rng.normal(size=m), rng.normal(size=m)
    B1, B2 = rng.normal(size=(m, 2)), rng.normal(size=(m, 2))
    x1, x2 = _block_solve(P, q, rr, T, B1, B2)
    K = np.block([[P, np.diag(q)], [np.diag(rr), T]])
    assert np.allclose(K @ np.vstack([x1, x2]), np.vstack([B1, B2]), atol=1e-12)


@pytest.mark.parametrize("name, point", [("hemisphere", (5.0, -12.5)), ("drum", (4.0, -9.0)),
                                         ("paraboloid", (-6.0, -11.0))])
def test_spectral_matches_integration(name, point):
    surface = resolve_surface(name)
    path = projection_path(sample_sequence(CentralDesign(surface=name, points=(point,)), surface))
    rk = integrate_centroid(surface, path, 2, symmetric=True, rtol=1e-12)
    sp = integrate_centroid(surface, path, 2, symmetric=True, method="spectral")
    assert sp.length == pytest.approx(rk.length, rel=1e-10)
    S = np.linspace(0.0, rk.length, 97)
    assert np.max(np.abs(sp.state(S) - rk.state(S))) < 1e-8
    k_rk, k_sp = rk.geometry(S).kappa1, sp.geometry(S).kappa1
    assert np.max(np.abs(k_rk)) > 1e-3
    assert np.max(np.abs(k_sp - k_rk)) < 1e-9


def test_spectral_refuses_what_it_cannot_vouch_for(sphere):
    # two points per half: the projection has knots inside each half
    d = CentralDesign(surface="test", points=((4.0, -18.0), (2.0, -8.0)))
    path = projection_path(sample_sequence(d, sphere))
    with pytest.raises(DesignError, match="spectral solver cannot"):
        integrate_centroid(sphere, path, 3, symmetric=True, method="spectral")
    # "auto" then integrates
    line = integrate_centroid(sphere, path, 3, symmetric=True, method="auto")
    assert line.backward is None and hasattr(line.forward, "n_segments")


def test_marched_pieces_match_integration():
    """A far off-axis point: one Chebyshev piece cannot resolve the half, so
    pieces are marched from O; they still match the integrator."""
    surface = resolve_surface("hemisphere")
    d = CentralDesign(surface="hemisphere", points=((16.0, -8.0),))
    path = projection_path(sample_sequence(d, surface))
    sp = integrate_centroid(surface, path, 2, symmetric=True, method="spectral")
    assert sp.forward.n_pieces > 1
    rk = integrate_centroid(surface, path, 2, symmetric=True, rtol=1e-12)
    assert sp.length == pytest.approx(rk.length, rel=1e-10)
    S = np.linspace(0.0, rk.length, 151)
    assert np.max(np.abs(sp.state(S) - rk.state(S))) < 1e-8
    assert np.max(np.abs(sp.geometry(S).kappa1 - rk.geometry(S).kappa1)) < 1e-9
