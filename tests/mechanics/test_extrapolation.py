"""The extrapolation predictor (Options.extrapolate): the same states as the
tangent predictor in at most 3 linear solves per accepted step."""

import dataclasses

import numpy as np
import pytest

from studio.mechanics.benchmarks import elastica, hemisphere_ribbon, star_frame
from studio.mechanics.model import Support
from studio.mechanics.solver import Options, PathSolver, solve


def _roundoff(model, eps=3e-15):
    """The model with a design's round-off at its ends (lateral offsets and
    turns of ~1e-15, as a real design's model has)."""
    sup = tuple(Support(s.node, s.displacement + np.array([0.0, (-1) ** k * eps * 25, 0.0]),
                        s.rotation + np.array([0.0, 0.0, (-1) ** k * eps]), s.dofs)
                for k, s in enumerate(model.supports))
    return dataclasses.replace(model, supports=sup)


@pytest.mark.parametrize("model", [_roundoff(hemisphere_ribbon(60)), star_frame(8, 30),
                                   elastica(50, 0.5)],
                         ids=["hemisphere ribbon with round-off", "8-arm star", "elastica"])
def test_extrapolation_reaches_the_tangent_predictors_state(model):
    ext = solve(model)
    tan = solve(model, Options(extrapolate=0))
    size = float(np.ptp(model.nodes))
    assert ext.stable and tan.stable
    assert np.abs(ext.positions - tan.positions).max() < 1e-9 * size
    assert np.abs(ext.triads - tan.triads).max() < 1e-9
    assert np.allclose(ext.reactions, tan.reactions, rtol=1e-6, atol=1e-9)
    assert ext.lowest_eigenvalue == pytest.approx(tan.lowest_eigenvalue, rel=1e-6)
    assert ext.path.total_iterations < tan.path.total_iterations


def test_hemisphere_design_takes_at_most_three_solves_a_step():
    # issue 14's figure: the default design's cold solve, the tangent
    # predictor's solve counted as one (an extrapolated step has none)
    from studio.assembly.simulate import simulate
    from studio.design.central import CentralDesign

    path = solve(simulate(CentralDesign(surface="hemisphere")).model).path
    assert path.total_iterations / len(path.load_factors) <= 3.0
    assert path.rejected_steps == 0
    # every tangent is counted: one per iteration and accepted state at
    # least, a few more for the stability tests and the final state
    steps = len(path.load_factors)
    assert path.total_iterations + steps <= path.tangents <= 4 * steps


def test_extrapolation_lands_closer_than_the_tangent_predictor():
    # along the rotation factor g the shape is nearly quadratic: from the
    # third accepted state on, the extrapolated guess of the next state is
    # much nearer to it than the tangent predictor's
    ps = PathSolver(_roundoff(hemisphere_ribbon(60)))
    ratios = []
    orig = ps.step

    def step(lam_new, loose=False):
        if ps.mixed_on and len(ps.history) >= 3:
            saved, kstate = ps.save(), ps._kstate
            g_new = ps.gfun(lam_new)
            ps._set_dp(lam_new - ps.lam, g_new - ps.g)
            ps.predict(lam_new)
            x_tan = ps.x.copy()
            ps.restore(saved)
            ps._kstate = kstate
            ps.extrapolate(g_new)
            x_ext = ps.x.copy()
            ps.restore(saved)
            ok, it = orig(lam_new, loose)
            if ok:
                free = ps.p.free_nodes
                ratios.append(np.abs(x_ext - ps.x)[free].max()
                              / np.abs(x_tan - ps.x)[free].max())
            return ok, it
        return orig(lam_new, loose)

    ps.step = step
    ps.run_path(1.0)
    assert len(ratios) >= 5
    assert max(ratios) < 0.25 and np.median(ratios) < 0.1
