"""Eq. 29's four rings and their connector assembled (the family "lines"):
each ring's ends clamped at the seam in their target frames (the pads turned
in-plane by the cone's angular deficit shared between the two ends), the
release followed from flat with nothing below the substrate, and the
z-mirror-symmetric band solving to a z-mirror-symmetric framework."""

import math

import numpy as np
import pytest

from studio.assembly.simulate import simulate
from studio.design.sliced import SlicedDesign
from studio.design.surfaces import resolve_surface


@pytest.fixture(scope="module")
def rings():
    design = SlicedDesign(surface="general-29", n_slices=4, family="lines", wedge="full",
                          elements=30)
    surface = resolve_surface("general-29")
    return design, surface, simulate(design, surface=surface)


def test_each_ring_end_is_turned_in_plane_by_half_the_cone_deficit(rings):
    _, _, sim = rings
    for rib in sim.build.ribbons[:4]:
        twists = [e.twist for e in rib.ends]
        # the development of a ring around the apex turns 2 pi less the deficit:
        # the same on every ring (a cone), split equally by the z mirror
        assert twists[0] == pytest.approx(-twists[1], abs=1e-5)
        assert math.degrees(abs(twists[0])) == pytest.approx(21.4, abs=0.3)


def test_the_rings_rise_from_flat_to_near_the_band_above_the_substrate(rings):
    _, _, sim = rings
    path = sim.solution.path
    assert path.load_factors[-1] == 1.0 and sim.solution.stable
    for r, rib in zip(sim.ribbons[:4], sim.build.ribbons[:4], strict=True):
        assert r.points[:, 0].min() > -1e-3  # nothing below the platform
        # the bonded ends where the loads put them
        assert np.allclose(r.points[[0, -1]], rib.target.points[[0, -1]], atol=1e-6)
        top = len(r.points) // 2
        assert r.points[top, 0] == pytest.approx(rib.target.points[top, 0], rel=0.1)
    assert sim.errors.delta < 0.08  # the default layout; the optimum is in results/best


def test_the_z_mirror_symmetric_band_solves_to_a_z_mirror_symmetric_framework(rings):
    _, _, sim = rings
    for r in sim.ribbons[:4]:
        mirrored = r.points[::-1] * np.array([1.0, 1.0, -1.0])
        assert np.abs(r.points - mirrored).max() < 1e-4
    conn = sim.ribbons[4].points
    assert np.abs(conn[:, 2]).max() < 1e-4
