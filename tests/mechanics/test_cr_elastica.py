"""Case B: clamped-clamped elastica under end shortening (exact, elliptic integrals)."""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from studio.mechanics.benchmarks import elastica
from studio.mechanics.solver import Options, solve

EPS = (0.05, 0.10, 0.20, 0.30, 0.50)
TABLE = {  # beam-benchmarks.md: eps -> (h/L, P L^2 / EI)
    0.05: (0.140111, 40.4940), 0.10: (0.194924, 41.5703), 0.20: (0.266319, 43.9292),
    0.30: (0.314313, 46.6121), 0.50: (0.373306, 53.2741),
}
L, W, T = 100.0, 5.0, 0.1


def _exact(eps):
    k = brentq(lambda k: 2 * (1 - ellipe(k * k) / ellipk(k * k)) - eps, 1e-9, 1 - 1e-12)
    return k / ellipk(k * k), 16 * ellipk(k * k) ** 2


def test_table_is_the_elliptic_solution():
    for eps, (h, p) in TABLE.items():
        he, pe = _exact(eps)
        assert he == pytest.approx(h, abs=2e-6) and pe == pytest.approx(p, abs=2e-4)


def _run(n):
    """One path to eps = 0.5 recording the states at the table's shortenings."""
    m = elastica(n, 0.5, L=L, w=W, t=T)
    s = solve(m, Options(stops=tuple(e / 0.5 for e in EPS[:-1])))
    EI = 2500.0 * W * T**3 / 12
    states = [(sn.positions, sn.reactions) for sn in s.snapshots] + [(s.positions, s.reactions)]
    out = {}
    for eps, (x, r) in zip(EPS, states, strict=True):
        out[eps] = (x[n // 2, 0] / L, abs(r[1][2]) * L**2 / EI, x)
    return s, out


@pytest.fixture(scope="module")
def run50():
    return _run(50)


def test_B_elastica_50_elements_matches_the_table(run50):
    s, out = run50
    assert s.stable and s.lowest_eigenvalue > 0
    for eps in EPS:
        h, p, x = out[eps]
        h_ref, p_ref = TABLE[eps]
        assert abs(h / h_ref - 1) < 2e-3, eps
        assert abs(p / p_ref - 1) < 3e-3, eps
        # buckled upward, off the substrate, symmetric first mode
        assert x[1:-1, 0].min() > 0
        assert np.allclose(x[:, 0], x[::-1, 0], atol=1e-6 * L)


def test_B_error_falls_as_n_squared(run50):
    _, fine = run50
    _, coarse = _run(20)
    for eps in (0.1, 0.3, 0.5):
        for i in (0, 1):
            ec = abs(coarse[eps][i] / TABLE[eps][i] - 1)
            ef = abs(fine[eps][i] / TABLE[eps][i] - 1)
            assert 4.5 < ec / ef < 8.5, (eps, i, ec, ef)  # (50/20)^2 = 6.25


def test_B_without_imperfection_the_eigenmode_recovery_buckles_upward():
    """No upward bias: the flat compressed state becomes unstable, is perturbed
    along its lowest eigenmode towards +X and re-converged upward."""
    m = elastica(50, 0.5, L=L, w=W, t=T)
    s = solve(m, Options(imperfection=0.0))
    assert "eigenmode perturbation towards +X" in s.path.measures
    assert s.positions[25, 0] / L == pytest.approx(TABLE[0.5][0], rel=2e-3)
    assert s.positions[1:-1, 0].min() > 0 and s.stable
