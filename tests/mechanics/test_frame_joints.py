"""Ribbon frameworks: rigid joint nodes shared by several ribbons.

The joints are numbered last as a dense border of the band and solved by a
Schur complement (Options.bordered, the default); Options(bordered=False)
solves the same model on one reverse Cuthill-McKee band, the reference.
"""

import numpy as np
import pytest

from studio.mechanics.assembly import prepare
from studio.mechanics.benchmarks import hemisphere_ribbon, star_frame
from studio.mechanics.model import FrameModel, Support, rectangle_section
from studio.mechanics.rotations import expm_so3
from studio.mechanics.solver import Options, PathSolver, solve
from studio.mechanics.stability import critical_load_factor

UP = np.array([1.0, 0.0, 0.0])


def _arm(origin, direction, length, n, curve):
    """n + 1 points of an arm in the plane X = 0 from origin (point 0)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    side = np.cross(UP, d)
    s = np.linspace(0.0, length, n + 1)
    return origin + s[:, None] * d + (curve * s**2 / length)[:, None] * side


def _star(angles_deg=(0.0, 100.0, 230.0), lengths=(30.0, 24.0, 36.0), n=10, curve=0.1,
          push=0.15, rotate=True, w=3.0, t=0.05):
    """An irregular star of curved arms sharing node 0; each tip clamped, moved
    towards O by push times its distance and (rotate) turned to point up."""
    nodes, elements, sup = [np.zeros((1, 3))], [], []
    for j, (a, L) in enumerate(zip(angles_deg, lengths, strict=True)):
        phi = np.radians(a)
        pts = _arm(np.zeros(3), [0.0, np.cos(phi), np.sin(phi)], L, n, curve)[1:]
        first = 1 + j * n
        nodes.append(pts)
        idx = np.concatenate([[0], first + np.arange(n)])
        elements.append(np.column_stack([idx[:-1], idx[1:]]))
        tangent = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
        rot = 0.5 * np.pi * np.cross(-tangent, UP) if rotate else np.zeros(3)
        sup.append(Support(first + n - 1, -push * pts[-1], rot))
    el = np.concatenate(elements)
    sec = rectangle_section(np.full(el.shape[0], w), t, 2500.0, 0.34)
    return FrameModel(nodes=np.concatenate(nodes), elements=el,
                      e1=np.tile(UP, (el.shape[0], 1)), supports=tuple(sup), **sec)


def _ladder(n=12, rung=6, L=40.0, gap=10.0, push=0.15):
    """Two rails along Z at Y = -/+ gap/2 joined by a rung between their
    midpoints (two joints); the rails' ends clamped, moved inward and turned
    up like bonded ribbon ends. Mirror-symmetric about Y = 0."""
    rails = [_arm(np.array([0.0, y, -L / 2]), [0.0, 0.0, 1.0], L, n, 0.0)
             for y in (-gap / 2, gap / 2)]
    mid = n // 2
    rung_pts = _arm(rails[0][mid], [0.0, 1.0, 0.0], gap, rung, 0.0)[1:-1]
    nodes = np.concatenate([rails[0], rails[1], rung_pts])
    chain = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    r0 = 2 * (n + 1)
    rung_idx = np.concatenate([[mid], r0 + np.arange(rung - 1), [n + 1 + mid]])
    el = np.concatenate([chain, chain + n + 1, np.column_stack([rung_idx[:-1], rung_idx[1:]])])
    sup = []
    for base in (0, n + 1):
        for node, sgn in ((base, 1.0), (base + n, -1.0)):
            sup.append(Support(node, np.array([0.0, 0.0, sgn * push * L]),
                               np.array([0.0, sgn * np.pi / 2, 0.0])))
    sec = rectangle_section(np.full(el.shape[0], 3.0), 0.05, 2500.0, 0.34)
    return FrameModel(nodes=nodes, elements=el, e1=np.tile(UP, (el.shape[0], 1)),
                      supports=tuple(sup), **sec)


def _both(model, **kw):
    return (solve(model, Options(bordered=True, **kw)),
            solve(model, Options(bordered=False, **kw)))


def test_joints_are_numbered_last_as_a_border_of_a_narrow_band():
    p = prepare(star_frame(16, 30))
    assert p.nb == 6 and p.joints.tolist() == [0] and p.bw == 11
    assert p.free[p.n0:].tolist() == list(range(6))  # the joint's DOFs close the numbering
    ref = prepare(star_frame(16, 30), bordered=False)
    assert ref.nb == 0 and ref.bw > 60 and ref.joints.tolist() == [0]  # RCM interleaves the arms
    assert prepare(_ladder()).nb == 12
    chain = prepare(hemisphere_ribbon(20))
    assert chain.nb == 0 and chain.n0 == chain.free.size and chain.bw == 11


def test_a_star_solved_with_the_border_agrees_with_the_plain_band():
    m = _star()
    sb, sr = _both(m)
    assert sb.stable and sr.stable
    scale = np.abs(sr.positions).max()
    assert np.abs(sb.positions - sr.positions).max() < 1e-9 * scale
    assert np.abs(sb.rotations - sr.rotations).max() < 1e-9
    assert np.abs(sb.reactions - sr.reactions).max() < 1e-7 * np.abs(sr.reactions).max()
    assert sb.lowest_eigenvalue == pytest.approx(sr.lowest_eigenvalue, rel=1e-7)
    assert sb.positions[1:, 0].min() > -1e-6  # buckled upward, not through the substrate
    assert sb.positions[0, 0] > 1.0  # the joint is lifted by its arms


def test_the_joint_rotates_rigidly_with_its_arms():
    # one tip clamped and moved rigidly, the other arms free: the whole star
    # follows as a rigid body, every arm through the joint
    m0 = _star(push=0.0, rotate=False)
    R = expm_so3(np.array([0.4, -0.7, 0.5]))
    theta = np.array([0.4, -0.7, 0.5])
    tip = m0.supports[0].node
    Xt = m0.nodes[tip]
    c = np.array([1.0, 2.0, -3.0])
    m = FrameModel(**{**m0.__dict__, "supports": (Support(tip, c, theta),)})
    s = solve(m, Options(substrate=False, bordered=True))
    expect = (m.nodes - Xt) @ R.T + Xt + c
    assert np.abs(s.positions - expect).max() < 1e-9 * 40.0
    assert np.abs(s.rotations - R).max() < 1e-9
    # the angles between the arms' first chords at the joint are kept
    first = m.elements[m.elements[:, 0] == 0, 1]
    ch0 = m.nodes[first] - m.nodes[0]
    ch = s.positions[first] - s.positions[0]
    cos0 = ch0 @ ch0.T / np.outer(*2 * [np.linalg.norm(ch0, axis=1)])
    cos = ch @ ch.T / np.outer(*2 * [np.linalg.norm(ch, axis=1)])
    assert np.abs(cos - cos0).max() < 1e-10


def test_a_symmetric_star_solves_to_a_symmetric_shape():
    k, n = 5, 10
    s = solve(star_frame(k, n, curve=0.15))
    assert s.stable
    arms = s.positions[1:].reshape(k, n, 3)
    c, si = np.cos(2 * np.pi / k), np.sin(2 * np.pi / k)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -si], [0.0, si, c]])  # arm j -> arm j + 1
    assert np.abs(arms @ Rx.T - np.roll(arms, -1, axis=0)).max() < 1e-8 * 25.0
    # the joint moves along the axis only; it may turn about it (curved arms)
    assert np.abs(s.positions[0, 1:]).max() < 1e-8 * 25.0 and s.positions[0, 0] > 1.0
    assert np.abs(s.rotations[0][0, 1:]).max() < 1e-8 and np.abs(s.rotations[0][1:, 0]).max() < 1e-8


def test_a_star_of_identical_ribbons_reproduces_the_single_ribbon():
    # 8 straight arms = 4 hemisphere ribbons through O: each is centrosymmetric
    # and loads the joint with zero net force and moment
    s = solve(star_frame(8, 10))
    one = solve(hemisphere_ribbon(20))
    arm0 = s.positions[[0, *range(1, 11)]]  # along +Y: O to the tip
    half = one.positions[10:]  # the ribbon's half from O to its end at +Z
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])  # Y <-> Z
    assert np.abs(arm0 @ rot.T - half).max() < 1e-8 * 25.0


def test_a_ladder_with_two_joints_solves_and_stays_mirror_symmetric():
    m = _ladder()
    sb, sr = _both(m)
    assert sb.stable and sr.stable
    assert np.abs(sb.positions - sr.positions).max() < 1e-9 * 40.0
    n = 12
    rail0, rail1 = sb.positions[: n + 1], sb.positions[n + 1: 2 * n + 2]
    assert np.abs(rail0 * [1, -1, 1] - rail1).max() < 1e-8 * 40.0
    assert rail0[:, 0].max() > 5.0  # the rails buckled upward


def test_an_unstable_framework_is_detected_as_with_the_plain_band():
    # a flat star with its tips pushed inward and not turned: compressed, it
    # stays flat on the fundamental path under load control and loses
    # stability at the arms' buckling load
    m = _star(push=0.02, rotate=False)
    opt = dict(require_stable=False, imperfection=0.0)
    lam_b = critical_load_factor(m, options=Options(bordered=True, **opt))
    lam_r = critical_load_factor(m, options=Options(bordered=False, **opt))
    assert lam_b == pytest.approx(lam_r, rel=1e-5)
    for lam, stable in ((0.5 * lam_b, True), (3.0 * lam_b, False)):
        eig = []
        for bordered in (True, False):
            ps = PathSolver(m, Options(bordered=bordered, **opt))
            ok, _ = ps.step(lam)
            assert ok and ps.is_stable() is stable
            eig.append(ps.lowest_eigenvalue())
        assert (eig[0] > 0) is stable
        assert eig[0] == pytest.approx(eig[1], rel=1e-6)
    # past it, the eigenmode recovery finds the same stable buckled state
    past = _star(push=0.1, rotate=False)
    sb, sr = _both(past, imperfection=0.0)
    assert "eigenmode perturbation towards +X" in sb.path.measures
    assert sb.stable and sr.stable
    assert np.abs(sb.positions - sr.positions).max() < 1e-7 * 36.0


def test_path_memory_spares_a_framework_the_repeated_failed_steps():
    # with the displacement-based Newton, doubling after easy steps ran the
    # star back into the step size that had just failed, every few steps; the
    # cap after a failure avoids that (the mixed Newton needs neither)
    m = star_frame(8, 30)
    on = solve(m, Options(mixed_newton=False))  # then the default for a framework
    off = solve(m, Options(mixed_newton=False, path_memory=False))
    assert on.stable and off.stable
    assert on.path.rejected_steps < off.path.rejected_steps
    assert np.abs(on.positions - off.positions).max() < 1e-9 * 25.0
    # chains keep their paths: off unless asked for
    chain = hemisphere_ribbon(30)
    a = solve(chain, Options(mixed_newton=False))
    b = solve(chain, Options(mixed_newton=False, path_memory=False))
    assert a.path.iterations == b.path.iterations and np.array_equal(a.positions, b.positions)


def test_a_framework_warm_starts_after_its_precursor_changed():
    # 1 % more in-plane curvature of every arm: a new reference, not only new
    # loads; the start is carried over element by element through the joint
    base = solve(star_frame(8, 20, curve=0.0))
    moved = star_frame(8, 20, curve=0.01)
    warm = solve(moved, start=base)
    cold = solve(moved)
    assert warm.path.warm_start
    assert "warm start carried onto the new reference" in warm.path.measures
    assert warm.path.total_iterations <= 8 < cold.path.total_iterations
    assert np.abs(warm.positions - cold.positions).max() < 1e-6 * 25.0


def test_the_carried_start_of_a_chain_is_the_chain_transfer():
    from studio.assembly.frame import ribbon_model
    from studio.assembly.simulate import simulate
    from studio.assembly.warm import transfer
    from studio.design.central import CentralDesign
    from studio.design.ribbons import build_central
    from studio.mechanics.solver import carried_start

    d0 = CentralDesign(surface="hemisphere", points=((5.0, -15.0),))
    d1 = CentralDesign(surface="hemisphere", points=((5.25, -15.0),))
    sim = simulate(d0)
    model = ribbon_model(build_central(d1).ribbons[0], d1.material)
    x, Rg = carried_start(sim.solution, model)
    ref = transfer(sim.solution, sim.model, model)
    assert np.abs(x - ref.positions).max() < 1e-10 and np.abs(Rg - ref.rotations).max() < 1e-12
