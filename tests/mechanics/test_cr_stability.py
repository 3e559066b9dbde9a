"""Case D: lateral-torsional buckling of a ribbon cantilever (Timoshenko & Gere)."""

import numpy as np
import pytest

from studio.mechanics.model import FrameModel, Support, rectangle_section
from studio.mechanics.results import SolverError
from studio.mechanics.stability import critical_load_factor


def _cantilever(n=40, L=100.0, w=10.0, t=0.2, load_over_pcr=2.0):
    """Tip load along -Z at the centroid: Z is the width direction (e1 = +Y is
    the thickness), so the load acts in the strong plane."""
    X = np.zeros((n + 1, 3))
    X[:, 0] = np.linspace(0.0, L, n + 1)
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    sec = rectangle_section(np.full(n, w), t, 2500.0, 0.34)
    pcr = 4.013 * np.sqrt(sec["E"][0] * sec["I_weak"][0] * sec["G"][0] * sec["J"][0]) / L**2
    loads = np.zeros((n + 1, 6))
    loads[-1, 2] = -load_over_pcr * pcr
    m = FrameModel(nodes=X, elements=el, e1=np.tile([0.0, 1.0, 0.0], (n, 1)),
                   supports=(Support(0),), loads=loads, **sec)
    return m, pcr


def test_D_lateral_torsional_buckling_load_of_a_ribbon_cantilever():
    m, pcr = _cantilever()
    lam = critical_load_factor(m)
    assert abs(2.0 * lam - 1.0) < 0.01  # P_cr within 1 % of 4.013 sqrt(EI_weak GJ) / L^2


def test_D_no_instability_below_the_critical_load():
    m, _ = _cantilever(load_over_pcr=0.9)
    with pytest.raises(SolverError):
        critical_load_factor(m)
