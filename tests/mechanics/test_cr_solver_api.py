"""Solver behaviour beyond the benchmarks: warm start, failure, options, results."""

import numpy as np
import pytest

from studio.mechanics.benchmarks import hemisphere_ribbon
from studio.mechanics.model import FrameModel, Support, rectangle_section
from studio.mechanics.results import SolverError
from studio.mechanics.solver import Options, solve


@pytest.fixture(scope="module")
def base():
    return solve(hemisphere_ribbon(60))


def test_warm_start_after_a_one_percent_change_needs_few_iterations(base):
    moved = hemisphere_ribbon(60, width_scale=1.01, end_scale=1.01)
    warm = solve(moved, start=base)
    cold = solve(moved)
    assert warm.path.warm_start and "warm start" in warm.path.measures
    assert warm.path.total_iterations <= 8
    assert np.abs(warm.positions - cold.positions).max() < 1e-6 * 25.0
    assert warm.stable


def test_warm_start_falls_back_to_the_full_path_when_far_off(base):
    far = hemisphere_ribbon(60, end_scale=0.6)  # ends much closer: a different shape
    s = solve(far, start=base)
    cold = solve(far)
    assert np.abs(s.positions - cold.positions).max() < 1e-6 * 25.0
    assert s.stable and s.positions[1:-1, 0].min() > 0


def test_solution_conventions(base):
    s = base
    n = s.n_nodes
    assert s.positions.shape == (n, 3) and s.triads.shape == (n, 3, 3)
    # triads are rotations; e3 follows the centroid line, e1 starts as +X
    assert np.allclose(np.einsum("nji,njk->nik", s.triads, s.triads), np.eye(3), atol=1e-12)
    chord = np.diff(s.positions, axis=0)
    chord /= np.linalg.norm(chord, axis=1)[:, None]
    mid = 0.5 * (s.triads[:-1, :, 2] + s.triads[1:, :, 2])
    assert np.min(np.sum(mid * chord, axis=1)) > 0.999
    # both ends stand out of the plane: e3 = +X at the left end, -X at the right
    assert np.allclose(s.triads[0][:, 2], [1, 0, 0], atol=1e-12)
    assert np.allclose(s.triads[-1][:, 2], [-1, 0, 0], atol=1e-12)
    # reactions balance: sum of forces zero, thin-ribbon strains small
    assert s.reactions.shape == (2, 6)
    assert np.abs(s.reactions[0, :3] + s.reactions[1, :3]).max() < 1e-9
    assert 0 < s.max_strain.max() < 0.01
    assert s.path.load_factors[-1] == 1.0 and len(s.path.iterations) == len(s.path.load_factors)


def test_semicircle_strain_is_the_bending_strain():
    s = solve(hemisphere_ribbon(60, tapered=False, uniform_width=2.0))
    t = np.pi * 25.0 / 900.0
    assert np.allclose(s.max_strain, t / 2 / 25.0, rtol=3e-3)


def _impossible():
    """A ribbon whose ends are pulled apart by 50 %: no small-strain equilibrium
    the step control can reach within a tight step budget."""
    n = 10
    X = np.column_stack([np.zeros(n + 1), np.zeros(n + 1), np.linspace(0, 10, n + 1)])
    sec = rectangle_section(np.full(n, 1.0), 0.1, 2500.0, 0.34)
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return FrameModel(nodes=X, elements=el, e1=np.tile([1.0, 0, 0], (n, 1)),
                      supports=(Support(0), Support(n, np.array([0, 0, 5.0]))), **sec)


def test_failure_raises_solver_error_with_progress():
    with pytest.raises(SolverError) as exc:
        solve(_impossible(), Options(max_steps=5))
    err = exc.value
    assert isinstance(err, RuntimeError)
    assert 0.0 <= err.load_fraction < 1.0 and err.reason


def test_cancel_stops_the_solve():
    with pytest.raises(SolverError, match="cancelled"):
        solve(hemisphere_ribbon(30), Options(cancel=lambda: True))


def test_bad_model_is_rejected():
    m = _impossible()
    bad = FrameModel(nodes=m.nodes, elements=np.array([[0, 0]]), e1=m.e1[:1], E=m.E[:1],
                     G=m.G[:1], A=m.A[:1], I_weak=m.I_weak[:1], I_strong=m.I_strong[:1],
                     J=m.J[:1])
    with pytest.raises(ValueError):
        solve(bad)


def test_node_numbering_does_not_change_the_answer():
    """Scrambled numbering (banded through reverse Cuthill-McKee) and reversed
    element directions give the same assembled ribbon."""
    m = hemisphere_ribbon(30)
    ref = solve(m)
    rng = np.random.default_rng(5)
    perm = rng.permutation(m.n_nodes)  # new index of each old node
    inv = np.argsort(perm)
    el = perm[m.elements]
    el[::2] = el[::2, ::-1]  # flip every other element
    sup = tuple(Support(int(perm[s.node]), s.displacement, s.rotation) for s in m.supports)
    scrambled = FrameModel(nodes=m.nodes[inv], elements=el, e1=m.e1, E=m.E, G=m.G, A=m.A,
                           I_weak=m.I_weak, I_strong=m.I_strong, J=m.J, supports=sup,
                           half_t=m.half_t, half_w=m.half_w)
    s = solve(scrambled)
    assert np.abs(s.positions[perm] - ref.positions).max() < 1e-7 * 25.0
    assert np.allclose(s.reactions, ref.reactions, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_asymmetric_twisted_end_rotations_assemble_above_the_plane(seed):
    """Robustness beyond the benchmarks: unequal end pitches with a twist about
    the ribbon's axis (the 'full rotation of the end frame' reading of the
    wedges), other end distances and widths."""
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    m = hemisphere_ribbon(30, end_scale=float(rng.uniform(0.5, 1.2)),
                          width_scale=float(rng.uniform(0.6, 1.4)))
    s0, s1 = m.supports
    a0, a1 = np.pi / 2 * rng.uniform(0.3, 1.2, size=2)
    tw = rng.normal(scale=0.3, size=2)
    m = replace(m, supports=(replace(s0, rotation=np.array([0.0, a0, tw[0]])),
                             replace(s1, rotation=np.array([0.0, -a1, tw[1]]))))
    s = solve(m)
    assert s.stable and s.positions[1:-1, 0].min() > 0
    # the clamped ends sit exactly where the supports put them
    assert np.allclose(s.positions[0], m.nodes[0] + s0.displacement, atol=1e-12)
    assert np.abs(s.reactions[0, :3] + s.reactions[1, :3]).max() < 1e-8


def test_the_final_state_does_not_depend_on_the_path():
    """With and without the rotation lead the tapered ribbon reaches the same
    stable equilibrium."""
    a = solve(hemisphere_ribbon(60))
    b = solve(hemisphere_ribbon(60), Options(rotation_lead=1.0))
    assert np.abs(a.positions - b.positions).max() < 1e-6 * 25.0


def test_two_crossed_ribbons_joined_rigidly_at_the_centre():
    """Two hemisphere ribbons crossing at 90 degrees and sharing their middle
    node (a rigid joint, 4 supports, not a chain): by symmetry the joint
    carries nothing, so each ribbon takes the single ribbon's shape."""
    n = 30
    one = hemisphere_ribbon(n)
    ref = solve(one)
    c = n // 2
    # ribbon 2 along Y: new nodes for all but the shared centre
    Y = one.nodes[:, [0, 2, 1]]  # Z -> Y
    extra = np.delete(np.arange(n + 1), c)
    nodes = np.vstack([one.nodes, Y[extra]])
    idx2 = np.empty(n + 1, dtype=int)
    idx2[extra] = n + 1 + np.arange(n)
    idx2[c] = c
    el2 = idx2[one.elements]
    cat = lambda a: np.concatenate([a, a])  # noqa: E731
    s0, s1 = one.supports
    d = s0.displacement[2]
    sup = one.supports + (
        Support(int(idx2[0]), np.array([0.0, d, 0.0]), np.array([0.0, 0.0, -np.pi / 2])),
        Support(int(idx2[n]), np.array([0.0, -d, 0.0]), np.array([0.0, 0.0, np.pi / 2])),
    )
    m = FrameModel(nodes=nodes, elements=np.vstack([one.elements, el2]), e1=cat(one.e1),
                   E=cat(one.E), G=cat(one.G), A=cat(one.A), I_weak=cat(one.I_weak),
                   I_strong=cat(one.I_strong), J=cat(one.J), supports=sup,
                   half_t=cat(one.half_t), half_w=cat(one.half_w))
    s = solve(m)
    assert s.stable
    assert np.abs(s.positions[: n + 1] - ref.positions).max() < 1e-6 * 25.0
    assert np.abs(s.positions[idx2] - ref.positions[:, [0, 2, 1]]).max() < 1e-6 * 25.0
    assert np.allclose(s.reactions[:2], ref.reactions, atol=1e-9)


def test_a_warm_start_reuses_the_lowest_modes_for_the_same_eigenvalue():
    import studio.mechanics.linalg as linalg
    from studio.mechanics.linalg import lapack
    from studio.mechanics.solver import PathSolver

    a = solve(hemisphere_ribbon(40))
    m2 = hemisphere_ribbon(40, width_scale=1.01, end_scale=1.01)
    b = solve(m2, start=a)
    assert b.path.warm_start
    n = 6 * b.n_nodes
    assert b.modes.shape == (n, 4)
    assert np.all(b.modes.reshape(-1, 6)[[0, -1]] == 0.0)  # the clamped ends
    # the eigenvalue is the state's own, whatever block the iteration began with
    ps = PathSolver(m2)
    ps.x[:], ps.Rg[:] = b.positions, b.rotations
    ps.assemble(want_k=True)
    assert ps.lowest_eigenvalue() == pytest.approx(b.lowest_eigenvalue, rel=1e-9)
    # and a block from a nearby matrix needs fewer solves than a random one
    c = ps._factor()
    calls = []

    def counted(V):
        calls.append(1)
        return lapack.dpbtrs(c, V)[0]

    start = a.modes[ps.p.free]
    linalg._inverse_iteration(ps.p.free.size, counted, 4, 1e-10, 200)
    cold = len(calls)
    calls.clear()
    lam, _ = linalg._inverse_iteration(ps.p.free.size, counted, 4, 1e-10, 200, start)
    assert len(calls) < cold
    assert lam == pytest.approx(b.lowest_eigenvalue, rel=1e-9)
