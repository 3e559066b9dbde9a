"""The consistent tangent is the derivative of the internal forces."""

import numpy as np
import pytest

from studio.mechanics.element import element_forces, make_work
from studio.mechanics.rotations import dts_inv_t, expm_so3, logm_so3, ts_inv


def _frame(chord, e1):
    x = chord / np.linalg.norm(chord)
    y = e1 - (e1 @ x) * x
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _forces(x1, x2, R1, R2, R0, l0, sec, want_k=False):
    f = np.zeros(12)
    K = np.zeros((12, 12))
    pl = np.zeros(7)
    element_forces(x1, x2, R1, R2, R0, l0, *sec, f, K, pl, want_k, make_work(), np.zeros(7), False)
    return f, K, pl


def _fd_tangent(x1, x2, R1, R2, R0, l0, sec, h=1e-6):
    """Central differences; rotations perturbed by a spatial spin, R <- expm(h e_k) R,
    which is the variation the spin DOFs stand for."""
    K = np.zeros((12, 12))
    for j in range(12):
        blk, k = divmod(j, 3)
        fs = []
        for s in (h, -h):
            e = np.zeros(3)
            e[k] = s
            a1, a2, B1, B2 = x1.copy(), x2.copy(), R1.copy(), R2.copy()
            if blk == 0:
                a1 += e
            elif blk == 1:
                B1 = expm_so3(e) @ B1
            elif blk == 2:
                a2 += e
            else:
                B2 = expm_so3(e) @ B2
            fs.append(_forces(a1, a2, B1, B2, R0, l0, sec)[0])
        K[:, j] = (fs[0] - fs[1]) / (2 * h)
    return K


@pytest.mark.parametrize("seed", range(6))
def test_tangent_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    X1 = rng.normal(size=3)
    X2 = X1 + rng.normal(size=3)
    R0 = _frame(X2 - X1, rng.normal(size=3))
    l0 = np.linalg.norm(X2 - X1)
    sec = tuple(rng.uniform(0.2, 3.0, size=4) * np.array([100.0, 1.0, 1.0, 1.0]))
    # a large deformed state: big rigid rotation, moderate relative rotations
    Rrig = expm_so3(rng.normal(size=3) * 1.5)
    x1 = Rrig @ X1 + 0.2 * rng.normal(size=3)
    x2 = Rrig @ X2 + 0.2 * rng.normal(size=3)
    R1 = expm_so3(0.6 * rng.normal(size=3)) @ Rrig
    R2 = expm_so3(0.6 * rng.normal(size=3)) @ Rrig
    f, K, _ = _forces(x1, x2, R1, R2, R0, l0, sec, want_k=True)
    Kfd = _fd_tangent(x1, x2, R1, R2, R0, l0, sec)
    assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(Kfd).max()


def test_rigid_motion_gives_no_force():
    rng = np.random.default_rng(7)
    X1, X2 = np.zeros(3), np.array([1.0, 0.3, -0.2])
    R0 = _frame(X2 - X1, np.array([0.0, 0.0, 1.0]))
    Q = expm_so3(np.array([0.3, -2.9, 1.1]))  # beyond pi/2 in total
    t = rng.normal(size=3)
    f, _, pl = _forces(Q @ X1 + t, Q @ X2 + t, Q, Q, R0, np.linalg.norm(X2), (10.0, 1, 1, 1))
    assert np.abs(f).max() < 1e-12
    assert np.abs(pl).max() < 1e-12


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-3, 0.5, 2.0, 3.0, np.pi - 1e-7, np.pi])
def test_log_inverts_exp_up_to_pi(angle):
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    th = angle * axis
    back = logm_so3(expm_so3(th))
    assert np.allclose(back, th, atol=1e-7 if angle > 3.0 else 1e-13)


@pytest.mark.parametrize("angle", [1e-5, 0.05, 0.099, 0.101, 1.0, 2.5])
def test_ts_inverse_and_its_derivative(angle):
    rng = np.random.default_rng(3)
    th = angle * rng.normal(size=3) / np.sqrt(3)
    v = rng.normal(size=3)
    # T_s^{-1} inverts the left Jacobian: d expm(th) expm(th)^T = skew(T_s dth)
    h = 1e-7
    Ts = np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        dR = (expm_so3(th + e) - expm_so3(th - e)) / (2 * h) @ expm_so3(th).T
        Ts[:, k] = [dR[2, 1], dR[0, 2], dR[1, 0]]
    assert np.allclose(ts_inv(th) @ Ts, np.eye(3), atol=1e-7)
    H = np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        H[:, k] = (ts_inv(th + e).T @ v - ts_inv(th - e).T @ v) / (2 * h)
    assert np.allclose(dts_inv_t(th, v), H, atol=1e-7)
