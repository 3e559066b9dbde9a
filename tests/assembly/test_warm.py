"""The deformation transfer behind warm starts."""

import numpy as np

from studio.assembly.simulate import simulate
from studio.assembly.warm import transfer
from studio.design.central import CentralDesign


def test_transfer_onto_the_same_model_is_the_identity():
    sim = simulate(CentralDesign(surface="hemisphere", points=((5.0, -15.0),), elements=30))
    guess = transfer(sim.solution, sim.model, sim.model)
    assert np.allclose(guess.positions, sim.solution.positions, atol=1e-9)
    assert np.allclose(guess.triads, sim.solution.triads, atol=1e-9)


def test_transfer_keeps_element_lengths_of_the_new_precursor():
    a = simulate(CentralDesign(surface="hemisphere", points=((5.0, -15.0),), elements=30))
    b = simulate(CentralDesign(surface="hemisphere", points=((5.5, -15.0),), elements=30))
    guess = transfer(a.solution, a.model, b.model)
    new_l0 = np.linalg.norm(np.diff(b.model.nodes, axis=0), axis=1)
    old_stretch = (np.linalg.norm(np.diff(a.solution.positions, axis=0), axis=1)
                   / np.linalg.norm(np.diff(a.model.nodes, axis=0), axis=1))
    got = np.linalg.norm(np.diff(guess.positions, axis=0), axis=1) / new_l0
    assert np.allclose(got, old_stretch, rtol=1e-9)  # no membrane strain is introduced


# --- continuation along a move (issue 14: no cold fallback for moves <= 2 %) ---

import dataclasses  # noqa: E402
import math  # noqa: E402

from studio.assembly.simulate import _warm_only  # noqa: E402
from studio.design.surfaces import resolve_surface  # noqa: E402

HEMI = resolve_surface("hemisphere")
R_HEMI = 25.0  # mm, the hemisphere's radius: the surface size the 2 % refer to


def _same_equilibrium(a, b):
    """Two solutions of one design are the same state to the solver's tolerance
    (utol: 1e-7 of the model length per Newton increment)."""
    length = float(np.ptp(a.model.nodes, axis=0).max())
    assert a.stable == b.stable
    assert np.abs(a.solution.positions - b.solution.positions).max() < 1e-5 * length
    assert abs(a.errors.delta - b.errors.delta) < 1e-6 * max(abs(b.errors.delta), 1e-3)


def test_a_failed_warm_start_continues_in_substeps_to_the_cold_answer():
    design = CentralDesign(surface="hemisphere", points=((10.0, -5.0),))
    base = simulate(design, surface=HEMI)
    moved = dataclasses.replace(design, points=((10.0 + 0.04 * R_HEMI, -5.0),))
    sim = simulate(moved, surface=HEMI, start=base)
    # the direct warm start from the last shape does not converge at 4 % (at
    # 2 % it does since the solver's mixed Newton; the solver of 87b1244 fell
    # back to the full path there): the continuation is what works
    # (should the solver's warm start come to converge for this move too,
    # the framework test below still forces the continuation)
    if _warm_only(sim.model, None, base.solution) is None:
        assert sim.substeps >= 1
    assert not sim.fallback
    assert sim.solution.path.warm_start
    _same_equilibrium(sim, simulate(moved, surface=HEMI))  # the same branch as a cold solve


def test_no_cold_fallback_for_moves_up_to_2_percent():
    for y0, z0 in ((10.0, -5.0), (5.0, -12.5)):
        design = CentralDesign(surface="hemisphere", points=((y0, z0),))
        base = simulate(design, surface=HEMI)
        for k in range(8):
            a = 2 * math.pi * k / 8
            d = 0.02 * R_HEMI
            moved = dataclasses.replace(design, points=((y0 + d * math.cos(a),
                                                         z0 + d * math.sin(a)),))
            sim = simulate(moved, surface=HEMI, start=base)
            assert not sim.fallback, f"a cold solve after moving A by 2 % from {(y0, z0)}"
            if sim.substeps:
                _same_equilibrium(sim, simulate(moved, surface=HEMI))


def test_a_start_on_an_unrelated_design_is_still_solved():
    """A continuation that gives up ends in the full path: the right answer, flagged."""
    base = simulate(CentralDesign(surface="hemisphere", points=((10.0, -5.0),)), surface=HEMI)
    far = CentralDesign(surface="hemisphere", points=((-5.0, -15.0),))
    sim = simulate(far, surface=HEMI, start=base)
    _same_equilibrium(sim, simulate(far, surface=HEMI))
    assert sim.fallback or sim.substeps  # far beyond one warm start either way


def test_a_long_drag_of_warm_starts_keeps_the_supports_where_they_are_prescribed():
    """Each update starts from the last update's solution: what drifts in one
    carry must not compound (it did, x100 per update, until a cold fallback)."""
    from studio.mechanics.rotations import expm_so3

    design = CentralDesign(surface="hemisphere")
    sim = None
    for k in range(10):
        moved = dataclasses.replace(design, points=((0.1 * k, -12.5 - 0.15 * k),))
        sim = simulate(moved, surface=HEMI, start=sim)
        assert k == 0 or (sim.solution.path.warm_start and not sim.fallback), k
        for s in sim.model.supports:
            R = sim.solution.rotations[s.node]
            assert np.abs(R - expm_so3(np.asarray(s.rotation, dtype=float))).max() < 1e-12, k
            assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12, k


def test_a_framework_continues_in_substeps_to_the_cold_answer():
    """The 8-ribbon ellipsoid: an inner handle (and its mirror partners) moved
    by 12 % of the Y semi-axis. The solver's warm start converges for that
    move in 5 iterations; allowed 3, it does not, and the move is continued
    through intermediate frameworks instead (the mechanism a longer move or
    a harder surface relies on), to the cold solve's equilibrium."""
    from studio.design.document import load_source
    from studio.design.strategy import strategy_of
    from studio.mechanics.solver import Options

    design = load_source("ellipsoid").design
    surface = resolve_surface("ellipsoid")
    strategy = strategy_of(design)
    base = simulate(design, surface=surface)
    at = {h.name: h.position for h in strategy.handles(design, surface)}
    moved = strategy.move_handle(design, surface, "R2.C1", np.add(at["R2.C1"], (1.8, 0.0)))
    few = Options(warm_start_max_iter=3)
    sim = simulate(moved, surface=surface, start=base, options=few)
    assert _warm_only(sim.model, few, base.solution) is None
    assert sim.substeps >= 1 and not sim.fallback
    _same_equilibrium(sim, simulate(moved, surface=surface))
