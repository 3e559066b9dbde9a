"""A sliced framework (Sec. 3) through the seam: one frame model whose
joints are the connector's crossings, solved at once, symmetric where the
surface is."""

import numpy as np
import pytest

from studio.assembly.framework import framework_model
from studio.assembly.simulate import simulate
from studio.design.sliced import SlicedDesign
from studio.design.sliced_build import build_sliced, flat_overlap
from studio.design.surfaces import resolve_surface


@pytest.fixture(scope="module")
def arch():
    design = SlicedDesign(surface="arch", elements=30)
    surface = resolve_surface("arch")
    return design, surface, simulate(design, surface=surface)


def test_the_model_shares_each_joint_node_and_bonds_only_the_slice_ends(arch):
    design, _, sim = arch
    build, model, parts = sim.build, sim.model, sim.parts
    n = design.n_slices
    again, maps = framework_model(build, design.material)
    assert again.n_nodes == model.n_nodes == sum(len(p) for p in parts) - n
    for joint in build.joints:
        (s, i), (c, j) = joint.members
        assert maps[s][i] == maps[c][j]
        # four elements meet at an inner joint, three at the connector's ends
        count = np.count_nonzero(model.elements == maps[s][i])
        assert count == (3 if j in (0, build.ribbons[c].target.n_elements) else 4)
    assert len(model.supports) == 2 * n
    supported = {s.node for s in model.supports}
    assert not supported & set(parts[n].tolist())  # the connector is not bonded


def test_the_symmetric_arch_assembles_to_a_symmetric_framework(arch):
    design, _, sim = arch
    assert sim.stable
    n = design.n_slices
    pts = [r.points for r in sim.ribbons]
    for k in range(n):
        mirror = pts[n - 1 - k] * np.array([1.0, -1.0, 1.0])  # y -> -y
        assert np.allclose(pts[k], mirror, atol=1e-6)
        flipped = pts[k][::-1] * np.array([1.0, 1.0, -1.0])  # z -> -z, run backwards
        assert np.allclose(pts[k], flipped, atol=1e-6)
        e, f = sim.ribbon_errors[k], sim.ribbon_errors[n - 1 - k]
        assert e.delta == pytest.approx(f.delta, rel=1e-6)
    # every ribbon buckled up, the slices' ends stayed on the plane
    for k, r in enumerate(sim.ribbons):
        inner = r.points[1:-1, 0]
        assert inner.min() > 0.0
        if k < n:
            assert np.allclose(r.points[[0, -1], 0], 0.0, atol=1e-6)
    # eq. 21: the mean over all ribbons, the connector included
    per = [e.delta for e in sim.ribbon_errors]
    assert sim.errors.delta == pytest.approx(np.mean(per), rel=1e-12)
    assert 0.0 < sim.errors.delta < 0.5


def test_touching_flat_outlines_are_reported_not_refused():
    # eq. 28's outer slices curve towards their neighbours in the flat: the
    # cut edges meet though the centroids do not cross
    build = build_sliced(SlicedDesign(surface="general-28", elements=30))
    assert flat_overlap(build.ribbons, 7) is None
    msg = flat_overlap(build.ribbons, 7, outlines=True)
    assert msg is not None and msg.startswith("slice ") and "flat outline crosses" in msg
