"""The mixed Newton (Options.mixed_newton): the same states as the
displacement-based Newton, in fewer iterations, and no amplification of a
design's round-off out-of-plane asymmetry."""

import dataclasses

import numpy as np
import pytest

from studio.mechanics.benchmarks import hemisphere_ribbon, star_frame
from studio.mechanics.model import Support
from studio.mechanics.solver import Options, PathSolver, solve


def _roundoff(model, eps=3e-15):
    """The model with a design's round-off: lateral (Y) offsets of the ends
    and a turn about Z of ~1e-15, as studio design hemisphere's model has."""
    sup = tuple(Support(s.node, s.displacement + np.array([0.0, (-1) ** k * eps * 25, 0.0]),
                        s.rotation + np.array([0.0, 0.0, (-1) ** k * eps]), s.dofs)
                for k, s in enumerate(model.supports))
    return dataclasses.replace(model, supports=sup)


@pytest.mark.parametrize("model", [_roundoff(hemisphere_ribbon(60)), star_frame(8, 30)],
                         ids=["hemisphere ribbon with round-off", "8-arm star"])
def test_mixed_newton_reaches_the_same_state_in_fewer_iterations(model):
    mixed = solve(model)
    plain = solve(model, Options(mixed_newton=False))
    assert mixed.stable and plain.stable
    r = 25.0
    assert np.abs(mixed.positions - plain.positions).max() < 1e-9 * r
    assert np.abs(mixed.triads - plain.triads).max() < 1e-9
    assert mixed.lowest_eigenvalue == pytest.approx(plain.lowest_eigenvalue, rel=1e-6)
    assert mixed.path.total_iterations < 0.75 * plain.path.total_iterations
    assert mixed.path.rejected_steps <= plain.path.rejected_steps


def test_round_off_asymmetry_costs_the_mixed_newton_nothing():
    # the displacement-based Newton amplified the 1e-15 out-of-plane residual
    # 10-1000x per step until steps diverged; the mixed one keeps the path of
    # the exactly planar ribbon
    exact = hemisphere_ribbon(60)
    noisy = _roundoff(exact)
    a, b = solve(exact), solve(noisy)
    assert b.path.rejected_steps == 0
    assert b.path.load_factors == pytest.approx(a.path.load_factors, rel=1e-9)
    plain = solve(noisy, Options(mixed_newton=False))
    assert plain.path.rejected_steps > 0  # what it fixes
    assert np.abs(b.positions - a.positions).max() < 1e-9 * 25.0


def test_stability_is_judged_on_the_states_own_tangent():
    # after every accepted step the tangent left for the stability test is
    # the state's own or has stresses within stress_gap of it, relative to
    # the largest of each kind (axial force; end moments, here as the local
    # rotations they are linear in): the geometric stiffness a stress adds
    # is proportional to it, so that is the error the stability test sees
    # (a small in-plane moment can differ by more relative to itself: the
    # extrapolation predictor's states do, by 5e-3 at 2e-5 of the largest)
    ps = PathSolver(_roundoff(hemisphere_ribbon(40)))
    checked = []
    orig = ps.accept

    def accept(before, prev):
        own = ps.plocal.copy()
        if ps.nt_on:
            diff = np.abs(ps.plt - own)
            axial = diff[:, 0].max() / np.abs(own[:, 0]).max()
            moments = diff[:, 1:].max() / np.abs(own[:, 1:]).max()
            checked.append(max(axial, moments))
        return orig(before, prev)

    ps.accept = accept
    ps.run_path(1.0)
    assert checked and max(checked) <= ps.opt.stress_gap * 1.0001


@pytest.mark.parametrize("point", [(4.0, -13.0), (12.0, -4.0), (8.5, -9.0)])
def test_designs_reach_the_displacement_newtons_state(point):
    # real central designs (their models carry the round-off and twisted ends
    # the analytic ribbons lack): the same equilibrium and stability
    from studio.assembly.simulate import simulate
    from studio.design.central import CentralDesign

    model = simulate(CentralDesign(surface="hemisphere", points=(point,))).model
    mixed = solve(model)
    plain = solve(model, Options(mixed_newton=False))
    assert mixed.stable == plain.stable
    assert np.abs(mixed.positions - plain.positions).max() < 1e-9 * 25.0
    assert np.allclose(mixed.reactions, plain.reactions, rtol=1e-6, atol=1e-10)
    assert mixed.path.total_iterations < plain.path.total_iterations


def test_what_the_displacement_newton_solves_stays_solved():
    # the sliced general-28: near lam = 0.0014 the mixed tangent cycles; the
    # solve falls back to the displacement-based Newton and says so
    from studio.assembly.framework import framework_model
    from studio.design.document import load_source
    from studio.design.strategy import strategy_of
    from studio.design.surfaces import resolve_surface

    design = load_source("general-28").design
    built = strategy_of(design).build(design, resolve_surface(design.surface))
    model, _ = framework_model(built, design.material)
    sol = solve(model)
    plain = solve(model, Options(mixed_newton=False))
    assert any(m.startswith("mixed Newton failed") for m in sol.path.measures)
    assert sol.stable == plain.stable
    assert np.abs(sol.positions - plain.positions).max() < 1e-9 * float(np.ptp(model.nodes))
