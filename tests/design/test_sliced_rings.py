"""Eq. 29's cone band sliced along its rings t = const (the family "lines"):
each ring's two ends stand on the platform at the seam, the seam gap apart,
the connector runs through the rings' tops, the z mirror ties the sample
points, and a layout the rings cannot make is refused naming the slice."""

import math

import numpy as np
import pytest

from studio.design.caged_build import _psi_at_joint
from studio.design.errors import DesignError
from studio.design.sliced import (
    SlicedDesign,
    cuts_of,
    family_of,
    ground_problem,
    mirrors_of,
    orbits,
    slicing,
)
from studio.design.sliced_build import build_sliced
from studio.design.strategy import strategy_named, strategy_of
from studio.design.surfaces import resolve_surface

SCALE = 16.0  # the preset's mm per unit


@pytest.fixture(scope="module")
def cone():
    surface = resolve_surface("general-29")
    design = strategy_named("sliced").default_design("general-29")
    return design, surface, build_sliced(design, surface)


def ring_t(p):
    """The ring parameter t of points (m, 3) mm of eq. 29: the plane y - sqrt(3) x = (2t - 3)/2."""
    p = np.asarray(p) / SCALE
    return ((p[:, 1] - math.sqrt(3.0) * p[:, 0]) * 2.0 + 3.0) / 2.0


def test_the_preset_slices_along_its_rings_and_is_no_longer_refused(cone):
    design, surface, _ = cone
    assert design.n_slices == 4 and design.family == "lines" and design.wedge == "full"
    assert ground_problem(surface) is None
    # left to choose, the strategy finds the rings by itself
    auto = SlicedDesign(surface="general-29", n_slices=4)
    assert family_of(auto, surface) == "lines"
    sl = slicing(auto, surface)
    assert sl.across == 1 and np.allclose(sl.offsets, [0.125, 0.375, 0.625, 0.875])


def test_each_ring_is_a_plane_section_and_its_ends_meet_the_seam_a_gap_apart(cone):
    design, surface, build = cone
    for k, rib in enumerate(build.ribbons[:4]):
        pts = rib.target.points
        t = ring_t(pts)
        # the centroid is the mean of two rings, a ring itself (homothetic ellipses)
        assert np.ptp(t) < 2e-3, (k, np.ptp(t))
        assert abs(t.mean() - (0.125 + 0.25 * k)) < 2e-3
        a, b = pts[0], pts[-1]
        # both ends on the plane x = 0 (to PLANE_TOL), astride the seam z = 0,
        # at its y = (2t - 3)/2, seam_gap apart along it
        assert abs(a[0]) < 0.05 and abs(b[0]) < 0.05
        assert a[2] > 0 > b[2] and abs(a[2] + b[2]) < 1e-6
        assert abs(np.linalg.norm(a - b) - design.seam_gap) < 0.01
        assert abs(a[1] / SCALE - (2 * t.mean() - 3) / 2) < 0.01
        # the end frames are flat: e1 is the platform's normal, the tangent along the seam
        assert abs(rib.target.e1[0][0]) > 0.999 and abs(rib.target.e3[0][2]) > 0.99
        assert all(e.incline < math.radians(3) for e in rib.ends)
        # the ring rises to its top, the other side of the apex
        assert pts[:, 0].max() > 0.9 * math.sqrt(3) * (3 - 2 * t.mean()) / 4 * SCALE


def test_the_connector_runs_along_the_top_generator_through_every_ring_top(cone):
    design, _, build = cone
    conn = build.ribbons[4]
    for joint in build.joints:
        (s, i), (_, j) = joint.members
        top = build.ribbons[s].target.points[i]
        assert np.allclose(conn.target.points[j], top, atol=1e-9)
        # the top of ring k: alpha = 3 pi / 2, (sqrt(3), 1, 0) (3 - 2t) / 4
        t = ring_t(top[None])[0]
        assert np.allclose(top / SCALE, np.array([math.sqrt(3), 1.0, 0.0]) * (3 - 2 * t) / 4,
                           atol=1e-3)
        # the joint keeps the target angle between ring and connector in the flat
        E3s, E3c = build.ribbons[s].precursor.E3[i], conn.precursor.E3[j]
        flat = math.atan2(E3s[2], E3s[1]) - math.atan2(E3c[2], E3c[1])
        target = _psi_at_joint(build.ribbons[s].target, i) - _psi_at_joint(conn.target, j)
        assert abs(math.remainder(flat - target, 2 * math.pi)) < 1e-9
    # a straight line: the top generator of the cone
    p = conn.target.points
    d = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    off = (p - p[0]) - np.outer((p - p[0]) @ d, d)
    assert np.abs(off).max() < 1e-3 and abs(d[0] / d[1]) == pytest.approx(math.sqrt(3), rel=1e-3)


def test_the_z_mirror_ties_each_ring_to_itself_reversed(cone):
    design, surface, _ = cone
    assert mirrors_of(design, surface) == ("along",)
    obs = orbits(design, surface)
    # per ring and line: A~D, B~C, M alone on the mirror: 3 orbits, 24 in all
    assert len(obs) == 24 and sum(o.fixed_r for o in obs) == 8
    space = strategy_of(design).variables(design, surface, widths=True)
    # 8 x (A s, B s r, M s): 32 point variables, 5 ribbons x (w1, w2)
    assert len(space.names) == 4 * 2 * 4 + 10
    c = np.asarray(cuts_of(design, surface))
    assert np.allclose(c[:, :, ::-1, 0], c[:, :, :, 0], atol=1e-9)
    assert np.allclose(c[:, :, ::-1, 1], -c[:, :, :, 1], atol=1e-9)


def test_a_moved_handle_moves_its_mirror_and_the_design_round_trips(cone):
    design, surface, _ = cone
    st = strategy_of(design)
    cuts = np.asarray(cuts_of(design, surface))
    b = cuts[1, 0, 1] + np.array([0.15, 0.3])
    moved = st.move_handle(design, surface, "S2.B1", tuple(b))
    c = np.asarray(moved.cuts)
    assert np.allclose(c[1, 0, 3], [c[1, 0, 1, 0], -c[1, 0, 1, 1]], atol=1e-9)
    space = st.variables(moved, surface, widths=False)
    again = st.design_at(moved, surface, space, space.start)
    assert np.allclose(np.asarray(again.cuts), c, atol=1e-7)


def test_rings_that_cannot_be_built_are_refused_naming_the_slice(cone):
    design, surface, _ = cone
    st = strategy_of(design)
    cuts = np.array(cuts_of(design, surface))
    # ring 2's line 1 pushed across ring 3's line 2 at B
    cuts[1, 0, 1] = cuts[2, 1, 1] + 0.5 * (cuts[2, 0, 1] - cuts[2, 1, 1])
    crossed = SlicedDesign(**{**design.__dict__, "cuts": cuts})
    problems = st.check(crossed, surface)
    assert problems and problems[0].startswith("slice 2:") and "\n" not in problems[0]
    with pytest.raises(DesignError, match=r"^slice 2: "):
        build_sliced(crossed, surface)
    # a seam gap so wide the ends climb off the platform
    wide = SlicedDesign(**{**design.__dict__, "seam_gap": 12.0})
    with pytest.raises(DesignError, match=r"family 'lines'.* 12 mm apart"):
        build_sliced(wide, surface)
    with pytest.raises(DesignError, match="seam_gap must be positive"):
        SlicedDesign(surface="general-29", seam_gap=0.0)
    with pytest.raises(DesignError, match="family must be one of"):
        SlicedDesign(surface="general-29", family="rings")
    # a surface with no parameter lines at all
    with pytest.raises(DesignError, match="family 'lines': the surface is not a parametric"):
        build_sliced(SlicedDesign(surface="arch", family="lines"))


def test_the_project_file_keeps_the_family_and_the_seam_gap(cone):
    from studio.design.document import DesignDocument

    design, _, _ = cone
    wider = SlicedDesign(**{**design.__dict__, "seam_gap": 3.0})
    doc = DesignDocument(design=wider)
    strategy = doc.to_dict()["strategy"]
    assert strategy["family"] == "lines" and strategy["seam_gap"] == 3.0
    assert DesignDocument.from_json(doc.to_json()).design == wider
