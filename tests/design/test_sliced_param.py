"""Sliced frameworks on the paper's parametric surfaces (issue 13, eqs. 26, 27).

Eq. 26 must build its default 7-slice layout within a stated evaluation
budget (the parametric normal once cost a Newton inversion per query: the
middle slice took over 400,000 evaluations); eq. 27 stands on its plane
x = 0.5 (docs/surfaces.md, "Trimmed surfaces") and its slices end there.
"""

from __future__ import annotations

import numpy as np
import pytest

from studio.design.centroid import integrate_centroid
from studio.design.errors import DesignError
from studio.design.sliced import MID_SLOT, PLANE_TOL, SlicedDesign, _extent
from studio.design.sliced_build import build_sliced, check_layout
from studio.design.strategy import strategy_named
from studio.design.surfaces import resolve_surface
from studio.geometry import load_preset
from studio.geometry.expr import EvaluationLimit, evaluation_budget

#: evaluations each slice centroid of eq. 26's default layout may take (measured:
#: 10,523-14,581 with the float Newton; the budget a centroid may take is 50,000)
SLICE_BUDGET = 20_000


@pytest.fixture(scope="module")
def eq26():
    surface = resolve_surface("general-26")
    design = strategy_named("sliced").default_design("general-26")
    problems, layouts, _, _ = check_layout(design, surface)
    assert not problems
    return design, surface, layouts


def test_every_slice_of_eq_26_integrates_within_its_budget(eq26):
    _, surface, layouts = eq26
    assert len(layouts) == 7
    for lay in layouts:
        with evaluation_budget(SLICE_BUDGET):
            line = integrate_centroid(surface, lay.path, start_knot=MID_SLOT, rtol=1e-9)
        assert 50.0 < line.length < 65.0  # the slices of the 35 x 52 x 13 mm spindle half


def test_a_budget_below_what_a_slice_needs_is_refused(eq26):
    _, surface, layouts = eq26
    with pytest.raises((DesignError, EvaluationLimit)), evaluation_budget(2_000):
        integrate_centroid(surface, layouts[3].path, start_knot=MID_SLOT, rtol=1e-9)


def test_eq_26_builds_its_default_layout(eq26):
    design, surface, _ = eq26
    build = build_sliced(design, surface)
    assert len(build.ribbons) == 8
    # symmetric about z = 0 (beta -> pi - beta): slice k and 6 - k have one length
    lengths = [r.target.S[-1] for r in build.ribbons[:7]]
    np.testing.assert_allclose(lengths, lengths[::-1], rtol=1e-9)


def test_the_float_rhs_line_equals_the_stencil_line_on_eq_26(eq26):
    _, surface, layouts = eq26
    lay = layouts[1]
    fast = integrate_centroid(surface, lay.path, MID_SLOT, rtol=1e-9)
    with evaluation_budget(10**9):
        from studio.design.centroid import _integrate_centroid

        ref = _integrate_centroid(surface, lay.path, MID_SLOT, rtol=1e-9, analytic=False)
    assert fast.length == pytest.approx(ref.length, rel=1e-8)
    S = np.linspace(0.0, fast.length, 21)
    assert np.max(np.abs(fast.state(S)[:, :3] - ref.state(S)[:, :3])) < 1e-6 * fast.length


def test_the_slices_of_eq_27_end_on_its_plane():
    design = strategy_named("sliced").default_design("general-27")
    surface = resolve_surface("general-27")
    build = build_sliced(design, surface)
    tol = PLANE_TOL * _extent(surface)
    printed = load_preset("general-27")
    for ribbon in build.ribbons[:7]:
        ends = ribbon.target.points[[0, -1]]
        assert np.all(np.abs(ends[:, 0]) <= tol)
        # on the plane x = 0.5 of the printed equation: its height there is 12.5 mm
        (a, b) = printed._params(ends[:, 1], ends[:, 2], trim=False)
        x = printed._P[0](alpha=a, beta=b) * printed.scale
        np.testing.assert_allclose(x, 12.5, atol=tol)
        assert np.all(ribbon.target.points[1:-1, 0] > 0.0)


def test_eq_27_printed_floats_and_is_refused_saying_how_high():
    spec = {k: v for k, v in resolve_surface("general-27").spec().items() if k != "plane"}
    with pytest.raises(DesignError, match=r"never meets the assembly plane x = 0.*8.84 mm above"):
        build_sliced(SlicedDesign(surface=spec))
