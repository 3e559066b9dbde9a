"""Case G (straight ribbon into the semicircle) and the tapered hemisphere ribbon."""

import numpy as np
import pytest

from studio.mechanics.benchmarks import hemisphere_ribbon
from studio.mechanics.solver import solve

R = 25.0
LS = np.pi * R


def _exact(n):
    S = np.linspace(0.0, LS, n + 1)
    return np.column_stack([R * np.sin(S / R), np.zeros_like(S), -R * np.cos(S / R)])


@pytest.mark.parametrize("n", [30, 60, 120, 240])
def test_G_straight_ribbon_assembles_into_the_standing_semicircle(n):
    s = solve(hemisphere_ribbon(n, tapered=False, uniform_width=2.0))
    Xe = _exact(n)
    err = np.linalg.norm(s.positions - Xe) / np.linalg.norm(Xe)
    assert err < (1e-3 if n >= 60 else 3e-3), err
    # neither straight-compressed nor below the plane; stable
    assert s.positions[1:-1, 0].min() > 0
    assert s.positions[:, 0].max() == pytest.approx(R, rel=2e-3)
    assert s.stable and s.lowest_eigenvalue > 0


@pytest.fixture(scope="module")
def tapered():
    return {n: solve(hemisphere_ribbon(n)) for n in (30, 60, 120, 240)}


def test_tapered_hemisphere_ribbon_apex_height(tapered):
    assert tapered[120].positions[:, 0].max() == pytest.approx(25.91, abs=0.01)


@pytest.mark.parametrize("n", [30, 60, 120, 240])
def test_tapered_ribbon_is_above_stable_and_symmetric(tapered, n):
    s = tapered[n]
    x = s.positions
    assert x[1:-1, 0].min() > 0
    assert s.stable and s.lowest_eigenvalue > 0
    # symmetric about the midpoint: X(S) = X(Ls - S), Z(S) = -Z(Ls - S)
    assert np.abs(x[:, 0] - x[::-1, 0]).max() <= 1e-6 * R
    assert np.abs(x[:, 2] + x[::-1, 2]).max() <= 1e-6 * R
    assert np.abs(x[:, 1]).max() <= 1e-6 * R


def test_tapered_ribbon_shape_converges_with_the_mesh(tapered):
    def at_quarters(s, n):  # nodes at S = k Ls / 6 exist for n divisible by 6
        return s.positions[[k * n // 6 for k in range(7)]]

    ref = at_quarters(tapered[240], 240)
    d = [np.abs(at_quarters(tapered[n], n) - ref).max() for n in (30, 60, 120)]
    assert d[0] > d[1] > d[2]
    assert d[1] / d[2] > 2.5  # roughly second order


def test_G_without_rotation_lead_the_eigenmode_recovery_finds_the_semicircle():
    """The safety net alone: rotations applied in proportion to the shortening
    (no lead), so the path meets unstable states; they are perturbed along the
    lowest eigenmode towards +X and re-converged to the stable branch."""
    from studio.mechanics.solver import Options

    n = 60
    s = solve(hemisphere_ribbon(n, tapered=False, uniform_width=2.0), Options(rotation_lead=1.0))
    Xe = _exact(n)
    assert np.linalg.norm(s.positions - Xe) / np.linalg.norm(Xe) < 1e-3
    assert s.stable and s.positions[1:-1, 0].min() > 0
