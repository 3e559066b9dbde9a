"""Cases A, C, E, F of beam-benchmarks.md: exact large-rotation answers."""

import numpy as np
import pytest

from studio.mechanics.model import FrameModel, Support, rectangle_section
from studio.mechanics.solver import Options, solve

L = 10.0


def _straight(n, sec, loads=None, supports=None):
    """Cantilever along +X from the origin, e1 = +Z (bending along Z is weak)."""
    X = np.zeros((n + 1, 3))
    X[:, 0] = np.linspace(0.0, L, n + 1)
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return FrameModel(nodes=X, elements=el, e1=np.tile([0.0, 0.0, 1.0], (n, 1)),
                      supports=supports or (Support(0),), loads=loads, **sec)


@pytest.mark.parametrize("n", [10, 50])
@pytest.mark.parametrize("f", [0.25, 0.5])
def test_A_rollup_by_end_moment_gives_the_regular_polygon(n, f):
    sec = rectangle_section(np.full(n, 1.0), 0.1, 1000.0, 0.3)
    EI = sec["E"][0] * sec["I_weak"][0]
    M = f * 2 * np.pi * EI / L
    loads = np.zeros((n + 1, 6))
    loads[-1, 4] = -M  # about -Y = e2: rolls the tip up along +Z = e1
    s = solve(_straight(n, sec, loads))
    # two-node chords: nodes on a regular polygon of side L/n with exterior angle 2 pi f / n
    a = 2 * np.pi * f / n
    k = np.arange(n)
    tip = (L / n) * np.array([np.cos(a * (k + 0.5)).sum(), 0.0, np.sin(a * (k + 0.5)).sum()])
    assert np.linalg.norm(s.positions[-1] - tip) <= 1e-6 * L
    if f == 0.5:
        assert s.positions[-1, 2] == pytest.approx(L / (n * np.sin(np.pi / (2 * n))), abs=1e-6 * L)
    e3 = s.triads[-1][:, 2]
    angle = np.arctan2(e3[2], e3[0]) % (2 * np.pi)
    assert abs(angle - 2 * np.pi * f) <= 1e-9
    assert s.stable


@pytest.mark.parametrize("theta", [np.pi / 2, np.pi, 1.5 * np.pi, 2 * np.pi])
def test_F_prescribed_end_rotation_past_pi(theta):
    n = 50
    sec = rectangle_section(np.full(n, 1.0), 0.1, 1000.0, 0.3)
    EI = sec["E"][0] * sec["I_weak"][0]
    tip = Support(n, rotation=np.array([0.0, -theta, 0.0]), dofs=(False,) * 3 + (True,) * 3)
    s = solve(_straight(n, sec, supports=(Support(0), tip)))
    # circle through the nodes (least squares in the XZ plane)
    P = s.positions[:, [0, 2]]
    A = np.column_stack([2 * P, np.ones(len(P))])
    c0, c1, c2 = np.linalg.lstsq(A, (P**2).sum(axis=1), rcond=None)[0]
    radius = np.sqrt(c2 + c0**2 + c1**2)
    assert np.abs(np.hypot(P[:, 0] - c0, P[:, 1] - c1) - radius).max() < 1e-9 * L
    assert abs(radius / (L / theta) - 1) < 1e-3
    assert np.abs(s.positions[:, 1]).max() < 1e-12
    # the reaction at the rotated end is the pure moment EI theta / L
    assert s.reactions[1][4] == pytest.approx(-EI * theta / L, rel=1e-7)
    assert np.abs(s.reactions[1][:3]).max() < 1e-9 * EI / L


def test_C_45_degree_bend():
    n = 32
    phi = np.linspace(0, np.pi / 4, n + 1)
    X = np.column_stack([100 * np.sin(phi), 100 * (1 - np.cos(phi)), np.zeros(n + 1)])
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    loads = np.zeros((n + 1, 6))
    loads[-1, 2] = 600.0
    o = np.ones(n)
    m = FrameModel(nodes=X, elements=el, e1=np.tile([0.0, 0.0, 1.0], (n, 1)), E=1e7 * o,
                   G=5e6 * o, A=o, I_weak=o / 12, I_strong=o / 12, J=0.141 * o,
                   supports=(Support(0),), loads=loads)
    s = solve(m, Options(stops=(0.5, 0.75)))
    table = {300: (58.54, 22.12, 40.47), 450: (51.98, 18.37, 48.70), 600: (46.90, 15.56, 53.60)}
    got = {round(600 * sn.load_factor): sn.positions[-1] for sn in s.snapshots}
    got[600] = s.positions[-1]
    for P, ref in table.items():
        assert np.abs(got[P] - np.array(ref)).max() <= 0.05, (P, got[P])


@pytest.mark.parametrize("beta_deg", [10, 30, 45, 60])
def test_E_helix_from_an_end_moment(beta_deg):
    n = 50
    o = np.ones(n)
    EI = 10.0
    b = np.radians(beta_deg)
    M0 = 2 * np.pi * EI / L
    mhat = np.array([np.sin(b), np.cos(b), 0.0])  # sin(beta) along the undeformed axis
    loads = np.zeros((n + 1, 6))
    loads[-1, 3:] = M0 * mhat
    sec = dict(E=1000 * o, G=400 * o, A=o, I_weak=0.01 * o, I_strong=0.01 * o, J=0.02 * o)
    # a dead 3D moment is not conservative: the symmetric part of the tangent says
    # nothing about stability here, so only the equilibrium is checked
    s = solve(_straight(n, sec, loads), Options(require_stable=False))
    exact_tip = L * np.sin(b) * mhat
    assert np.linalg.norm(s.positions[-1] - exact_tip) <= 3e-3 * L
    # one turn of a helix of radius L cos(beta) / (2 pi) about the moment's axis
    r = s.positions - np.outer(s.positions @ mhat, mhat)
    c = r[:-1].mean(axis=0)  # one full turn: the last node repeats the first
    radius = np.linalg.norm(r - c, axis=1)
    assert np.abs(radius - L * np.cos(b) / (2 * np.pi)).max() <= 3e-3 * L
