"""Design -> frame model -> assembled shape -> errors, through the real parts."""

import numpy as np
import pytest

from studio.assembly.frame import model_document, ribbon_model
from studio.assembly.simulate import SimulationError, simulate
from studio.design.central import CentralDesign
from studio.mechanics.solver import Options

R = 25.0


@pytest.fixture(scope="module")
def straight():
    return {
        n: simulate(CentralDesign(surface="hemisphere", elements=n)) for n in (30, 60, 120, 240)
    }


def test_straight_hemisphere_ribbon_stands_above_the_substrate_and_is_stable(straight):
    for n, sim in straight.items():
        x = sim.solution.positions[:, 0]
        assert sim.stable, n
        assert x[1:-1].min() > 0.0, n
        assert sim.solution.lowest_eigenvalue > 0.0


def test_straight_hemisphere_ribbon_is_symmetric_about_its_midpoint(straight):
    flip = np.diag([1.0, -1.0, -1.0])  # rotation by pi about X maps the ribbon onto itself
    for n, sim in straight.items():
        p = sim.solution.positions
        mirrored = p[::-1] @ flip.T
        assert np.linalg.norm(p - mirrored) / np.linalg.norm(p) < 1e-6, n


def test_straight_hemisphere_apex_matches_three_independent_codes(straight):
    # beam-benchmarks.md G: 25.91 mm at 120 elements (codes agree to 2e-3 mm)
    assert straight[120].solution.positions[:, 0].max() == pytest.approx(25.91, abs=0.01)


def test_straight_hemisphere_shape_converges_with_the_mesh(straight):
    apex = {n: s.solution.positions[:, 0].max() for n, s in straight.items()}
    # from 60 elements on, nodes fall on the kink of eq. 8's width (|S - Ls/2| =
    # a Ls) and the error falls as n^-2: halving the element halves it twice
    d2 = abs(apex[120] - apex[60])
    d3 = abs(apex[240] - apex[120])
    assert d3 < 0.35 * d2
    assert all(abs(apex[n] - apex[240]) < 5e-3 for n in apex)
    shapes = {n: s.solution.positions[:: n // 30] for n, s in straight.items()}
    change = [np.linalg.norm(shapes[b] - shapes[a]) for a, b in ((60, 120), (120, 240))]
    assert change[1] < 0.35 * change[0]


def test_all_ribbons_are_rotations_of_ribbon_zero(straight):
    sim = straight[60]
    n = len(sim.ribbons)
    assert n == 8
    r0, r1 = sim.ribbons[0], sim.ribbons[1]
    a = np.pi / 8
    rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    assert np.allclose(r1.points, r0.points @ rot.T, atol=1e-12)
    assert np.allclose(r0.u1, r0.points[:, 0])


def test_errors_of_the_straight_ribbon_are_those_of_its_assembled_shape(straight):
    sim = straight[60]
    t = sim.build.ribbons[0].target
    p = sim.solution.positions
    expect = np.linalg.norm(p - t.points) / np.linalg.norm(t.points)  # O at the origin
    assert sim.errors.delta_C == pytest.approx(expect, rel=1e-12)
    assert np.isnan(sim.errors.delta_theta)  # the great circle is untwisted


def test_warm_start_reaches_the_same_equilibrium():
    d0 = CentralDesign(surface="hemisphere", points=((-3.0, -12.0),))
    d1 = CentralDesign(surface="hemisphere", points=((-3.25, -12.0),))  # 1 % of r
    cold0 = simulate(d0)
    warm = simulate(d1, start=cold0)
    cold1 = simulate(d1)
    assert np.allclose(warm.solution.positions, cold1.solution.positions, atol=1e-5)
    assert warm.errors.delta == pytest.approx(cold1.errors.delta, rel=1e-5)


def test_a_point_outside_the_domain_is_a_design_error():
    with pytest.raises(SimulationError) as info:
        simulate(CentralDesign(surface="hemisphere", points=((30.0, 0.0),)))
    assert info.value.stage == "design"
    assert "outside" in str(info.value)


def test_a_solver_failure_names_the_load_fraction_reached():
    with pytest.raises(SimulationError) as info:
        simulate(CentralDesign(surface="hemisphere"), options=Options(max_steps=3))
    assert info.value.stage == "solver"
    assert info.value.load_fraction is not None and info.value.load_fraction < 1.0


def test_model_document_holds_what_an_independent_code_needs():
    from studio.design.ribbons import build_central

    d = CentralDesign(surface="hemisphere", elements=20)
    b = build_central(d)
    model = ribbon_model(b.ribbons[0], d.material)
    doc = model_document(model)
    assert np.array(doc["nodes"]).shape == (21, 3)
    assert np.array(doc["elements"]).shape == (20, 2)
    w = 0.5 * (b.ribbons[0].precursor.width[:-1] + b.ribbons[0].precursor.width[1:])
    t = b.ribbons[0].precursor.thickness
    assert np.allclose(doc["sections"]["I_weak"], w * t**3 / 12)
    assert np.allclose(doc["sections"]["G"], 2500 / (2 * 1.34))
    ends = [s["rotation"] for s in doc["supports"]]
    assert all(np.linalg.norm(r) == pytest.approx(np.pi / 2) for r in ends)


def test_a_one_percent_move_warm_starts_in_a_few_newton_iterations():
    # the drag case: A moved by 1 % of r changes the precursor itself
    d0 = CentralDesign(surface="hemisphere", points=((5.0, -15.0),))
    d1 = CentralDesign(surface="hemisphere", points=((5.25, -15.0),))
    warm = simulate(d1, start=simulate(d0))
    cold = simulate(d1)
    assert warm.solution.path.warm_start
    assert warm.solution.path.total_iterations <= 12
    assert cold.solution.path.total_iterations > 5 * warm.solution.path.total_iterations
    assert np.allclose(warm.solution.positions, cold.solution.positions, atol=1e-6)


def test_a_curved_flat_ended_ribbon_rises_above_the_substrate():
    # sinusoid rim: no end rotation chooses the side; with 16 ribbons this
    # curved design dipped below the substrate under the default upward bias
    d = CentralDesign(surface="sinusoid", points=((8.875, -20.463),), n_ribbons=16)
    sim = simulate(d)
    assert sim.stable
    assert sim.solution.positions[1:-1, 0].min() > 0.0
    assert 0.0 < sim.errors.delta < 1.0
