"""linalg.BorderedTangent against dense linear algebra on random bordered
matrices: the Schur solve and its fallbacks, the stability test, the lowest
eigenpair of the symmetric part."""

import numpy as np
import pytest

from studio.mechanics.linalg import BorderedTangent

N0, NB, BW = 120, 12, 5


def _band(rng, n, bw, diag):
    A = np.zeros((n, n))
    for o in range(-bw, bw + 1):
        idx = np.arange(max(0, -o), min(n, n - o))
        A[idx, idx + o] = rng.standard_normal(idx.size)
    A[np.diag_indices(n)] += diag
    return A


def _tangent(A, B, C, D, bw=BW):
    t = BorderedTangent(A.shape[0], D.shape[0], bw)
    for j in range(A.shape[0]):
        for i in range(max(0, j - bw), min(A.shape[0], j + bw + 1)):
            t.ab[2 * bw + i - j, j] = A[i, j]
    t.B[:] = B
    t.Ct[:] = C.T
    t.D[:] = D
    return t


def _border(rng, rows):
    """B, C nonzero only in the given rows (like a joint's neighbours)."""
    B = np.zeros((N0, NB))
    C = np.zeros((NB, N0))
    B[rows] = rng.standard_normal((len(rows), NB))
    C[:, rows] = rng.standard_normal((NB, len(rows)))
    return B, C


def _dense(A, B, C, D):
    return np.block([[A, B], [C, D]])


@pytest.mark.parametrize("rows", [[3, 60, 119], list(range(N0))])
def test_schur_solve_matches_the_dense_solve(rows):
    rng = np.random.default_rng(1)
    A = _band(rng, N0, BW, 12.0)
    B, C = _border(rng, rows)
    D = rng.standard_normal((NB, NB)) + 8.0 * np.eye(NB)
    t = _tangent(A, B, C, D)
    K = _dense(A, B, C, D)
    r = rng.standard_normal(N0 + NB)
    x = t.solve(r)
    assert np.abs(x - np.linalg.solve(K, r)).max() < 1e-10 * np.abs(x).max()
    xs = t.solve(r, shift=3.0)
    assert np.allclose(xs, np.linalg.solve(K + 3.0 * np.eye(N0 + NB), r), rtol=1e-10, atol=1e-12)
    assert np.allclose(t.sparse(symmetric=False).toarray(), K)


def test_a_zero_pivot_in_the_band_is_solved_with_pivoting():
    rng = np.random.default_rng(2)
    A = _band(rng, N0, BW, 12.0)
    A[0, 0] = 0.0  # the first pivot: elimination without pivoting stops here
    assert np.linalg.matrix_rank(A) == N0
    B, C = _border(rng, [10, 50, 100])
    D = rng.standard_normal((NB, NB)) + 8.0 * np.eye(NB)
    t = _tangent(A, B, C, D)
    r = rng.standard_normal(N0 + NB)
    x = t.solve(r)
    assert np.allclose(x, np.linalg.solve(_dense(A, B, C, D), r), rtol=1e-9, atol=1e-12)


def test_a_singular_band_with_a_regular_whole_is_solved_as_a_whole():
    # a chain DOF held only by the joint: A has a zero row and column there
    rng = np.random.default_rng(3)
    A = _band(rng, N0, BW, 12.0)
    A[70, :] = 0.0
    A[:, 70] = 0.0
    B, C = _border(rng, [70, 5])
    D = rng.standard_normal((NB, NB)) + 8.0 * np.eye(NB)
    K = _dense(A, B, C, D)
    assert np.linalg.matrix_rank(K) == N0 + NB
    t = _tangent(A, B, C, D)
    r = rng.standard_normal(N0 + NB)
    assert np.allclose(t.solve(r), np.linalg.solve(K, r), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("diag", [12.0, 1.5])  # definite; indefinite
def test_stability_and_the_lowest_eigenpair_of_the_symmetric_part(diag):
    rng = np.random.default_rng(4)
    A = _band(rng, N0, BW, diag)
    B, C = _border(rng, [0, 30, 90])
    D = rng.standard_normal((NB, NB)) + diag * np.eye(NB)
    K = _dense(A, B, C, D)
    Ks = 0.5 * (K + K.T)
    w = np.linalg.eigvalsh(Ks)
    t = _tangent(A, B, C, D)
    t.symmetrize()
    factor = t.cholesky()
    assert (factor is not None) == (w[0] > 0)
    assert t.lowest_eigenvalue(factor)[0] == pytest.approx(w[0], rel=1e-8, abs=1e-10)
    lam, v = t.lowest_mode()
    assert lam == pytest.approx(w[0], rel=1e-8, abs=1e-10)
    assert np.linalg.norm(Ks @ v - lam * v) < 1e-8 * np.abs(w).max() * np.linalg.norm(v)
    # a shift above -lambda_min makes it definite, one below does not
    assert t.cholesky(shift=-w[0] + 1e-6 * abs(w[0]) + 1e-9) is not None
    assert t.cholesky(shift=-w[0] - 1e-3 * abs(w[0]) - 1e-6) is None
