"""Frameworks solved as one frame model: the shared joint, symmetry, and the
central strategy's one-ribbon shortcut against the whole star."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from studio.assembly.framework import framework_model
from studio.assembly.simulate import ribbon_triads, simulate
from studio.design.caged import CagedDesign
from studio.design.central import CentralDesign
from studio.design.ribbons import build_central
from studio.design.strategy import Copy, Joint
from studio.design.surfaces import resolve_surface
from studio.mechanics.solver import solve

ELEMENTS = 30


@pytest.fixture(scope="module")
def caged_sim():
    return simulate(CagedDesign(surface="ellipsoid", elements=ELEMENTS))


def test_the_joint_node_is_shared_by_every_ribbon(caged_sim):
    build, model = caged_sim.build, caged_sim.model
    n = len(build.ribbons)
    assert model.n_nodes == n * (ELEMENTS + 1) - (n - 1)
    joint = {int(caged_sim.parts[k][i]) for k, (_, i) in enumerate(build.joints[0].members)}
    assert len(joint) == 1
    # every bonded end is clamped: two per ribbon
    assert len(model.supports) == 2 * n


def test_a_symmetric_framework_solves_to_a_symmetric_shape(caged_sim):
    c = caged_sim.build.center
    rib = caged_sim.ribbons
    # the mirror y -> -y maps ribbon 2 onto ribbon 8 run backwards
    for i, j in ((1, 7), (2, 6), (3, 5)):
        mirrored = rib[j].points.copy()
        mirrored[:, 1] = 2 * c[0] - mirrored[:, 1]
        np.testing.assert_allclose(rib[i].points, mirrored[::-1], atol=1e-6)
        assert caged_sim.ribbon_errors[i].delta == pytest.approx(
            caged_sim.ribbon_errors[j].delta, rel=1e-6)
    assert caged_sim.stable
    assert caged_sim.errors.delta == pytest.approx(
        np.mean([e.delta for e in caged_sim.ribbon_errors]), rel=1e-12)


def test_the_joint_turns_rigidly(caged_sim):
    # the sections of all ribbons at O turn by one rotation: angles between
    # the ribbons' tangents there are those of the flat precursor
    build, sol = caged_sim.build, caged_sim.solution
    tri = ribbon_triads(build, sol, caged_sim.parts)
    members = build.joints[0].members
    t_flat = [build.ribbons[r].precursor.E3[i] for r, i in members]
    t_now = [tri[k][i][:, 2] for k, (_, i) in enumerate(members)]
    for a in range(len(members)):
        for b in range(a + 1, len(members)):
            assert float(np.dot(t_now[a], t_now[b])) == pytest.approx(
                float(np.dot(t_flat[a], t_flat[b])), abs=0.02)


def test_n_identical_ribbons_solved_together_reproduce_the_central_shortcut():
    """The central strategy solves ribbon 0 alone; the whole star of its n
    rotations, joined at O and solved at once, gives the same shape."""
    design = CentralDesign(surface="hemisphere", elements=ELEMENTS)
    surface = resolve_surface("hemisphere")
    central = simulate(design, surface=surface)
    build = build_central(design, surface)
    mid = ELEMENTS // 2
    star = dataclasses.replace(
        build, solved=tuple(range(len(build.ribbons))),
        copies=tuple(Copy(k) for k in range(len(build.ribbons))),
        joints=(Joint("O", tuple((k, mid) for k in range(len(build.ribbons)))),),
    )
    model, parts = framework_model(star, design.material)
    assert model.n_nodes == len(build.ribbons) * ELEMENTS + 1
    sol = solve(model)
    for k, asm in enumerate(central.ribbons):
        np.testing.assert_allclose(sol.positions[parts[k]], asm.points, atol=1e-7 * 25.0)
