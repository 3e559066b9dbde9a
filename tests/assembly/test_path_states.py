"""The release path's states (studio.assembly.path_states): last state = the
solved shape, checked interpolation, the solver's strain at each state, and the
substrate and contact flags on constructed cases and on the hemisphere."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from studio.assembly.path_states import (
    ReleasePath,
    release_path,
    ribbon_contacts,
    section_heights,
    state_flags,
    triangle_distance,
)
from studio.assembly.simulate import simulate
from studio.design.document import load_source
from studio.geometry.errors import StudioInputError
from studio.mechanics.solver import Options


@pytest.fixture(scope="module")
def hemi():
    doc = load_source("hemisphere")
    return doc, simulate(doc), release_path(doc)


def test_last_state_is_the_solved_shape_and_the_first_the_flat_precursor(hemi):
    doc, sim, rp = hemi
    assert rp.fractions[0] == 0.0 and rp.fractions[-1] == 1.0
    assert np.all(np.diff(rp.fractions) > 0)
    assert len(rp.points) == len(sim.ribbons) == 8  # the one solved ribbon turned to each copy
    for k, r in enumerate(sim.ribbons):
        np.testing.assert_allclose(rp.points[k][-1], r.points, rtol=0, atol=1e-9)
        np.testing.assert_allclose(rp.triads[k][-1], r.triads, rtol=0, atol=1e-9)
        np.testing.assert_allclose(rp.points[k][0][:, 0], 0.0, atol=1e-12)  # flat on X = 0
        np.testing.assert_allclose(rp.height[k][0], 0.0, atol=1e-12)  # on the substrate
    # the strain is the solver's own measure, recomputed at the state
    np.testing.assert_allclose(rp.strain[0][-1], sim.solution.max_strain, rtol=1e-9, atol=1e-15)
    assert rp.max_strain()[-1] == pytest.approx(sim.max_strain, rel=1e-9)
    assert rp.max_strain()[0] < 1e-20  # flat and unstrained
    # the copies are turned about X through O: the same strain, the same heights
    np.testing.assert_allclose(rp.strain[3], rp.strain[0], atol=1e-15)
    np.testing.assert_allclose(rp.height[5], rp.height[0], atol=1e-9)


def test_an_intermediate_kept_state_is_the_solvers_state_there(hemi):
    doc, _, rp = hemi
    f = 0.5
    assert f in rp.fractions
    sim = simulate(doc, options=Options(stops=(f,)))
    snap = sim.solution.snapshots[0]
    assert snap.load_factor == f
    j = int(np.flatnonzero(rp.fractions == f)[0])
    np.testing.assert_allclose(rp.points[0][j], snap.positions, atol=1e-6)


def test_interpolation_between_kept_states_is_within_its_tolerance(hemi):
    doc, _, rp = hemi
    assert rp.interp_tol == pytest.approx(2e-3 * np.ptp(rp.points[0][-1], axis=0).max(), rel=0.5)
    assert 0.0 < rp.interp_error <= rp.interp_tol
    # a midpoint that was dropped: solved directly, the interpolation misses it by < tol
    lo, hi = 0.5, 0.55
    assert lo in rp.fractions and hi in rp.fractions
    mid = 0.525
    assert mid not in rp.fractions
    sim = simulate(doc, options=Options(stops=(mid,)))
    got = rp.at(mid)
    err = np.abs(got.points[0] - sim.solution.snapshots[0].positions).max()
    assert 0.0 < err <= rp.interp_tol
    # next to 0 too, where the ends' turn goes as sqrt(fraction): the
    # interpolation is linear in fraction ** 0.5 (the solver's rotation factor)
    assert rp.lead == 0.5 and rp.unresolved == 0
    lo, hi = rp.fractions[0], rp.fractions[1]
    mid = 0.5 * (lo + hi)
    near = simulate(doc, options=Options(stops=(mid,))).solution.snapshots[0].positions
    err0 = np.abs(rp.at(mid).points[0] - near).max()
    assert 0.0 < err0 <= rp.interp_tol
    # interpolated frames stay orthonormal
    T = got.triads[2]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", T, T), np.broadcast_to(np.eye(3), T.shape),
                               atol=1e-12)
    # at a kept fraction, at() is that state itself
    j = 10
    np.testing.assert_array_equal(rp.at(rp.fractions[j]).points[1], rp.points[1][j])


def test_the_hemisphere_path_raises_no_flag(hemi):
    _, _, rp = hemi
    assert rp.dip_fractions.size == 0
    assert rp.contact_fractions.size == 0
    assert rp.min_height().min() >= -rp.substrate_tol


def _final(rp):
    arcs = [np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p[0], axis=0), axis=1))])
            for p in rp.points]
    held = []
    for p in rp.points:
        h = np.zeros(len(p[0]), dtype=bool)
        h[[0, -1]] = True
        held.append(h)
    return [p[-1].copy() for p in rp.points], [t[-1].copy() for t in rp.triads], arcs, held


def test_dip_flag_fires_on_a_ribbon_pushed_under_the_substrate(hemi):
    _, _, rp = hemi
    pts, tri, arcs, held = _final(rp)
    d0, _ = state_flags(pts, tri, rp.width, arcs, rp.thickness, held, rp.substrate_tol)
    assert len(d0) == 0
    pts[2] = pts[2] - np.array([3.0, 0.0, 0.0])  # ribbon 3 three millimetres lower
    dips, _ = state_flags(pts, tri, rp.width, arcs, rp.thickness, held, rp.substrate_tol)
    assert len(dips) > 0 and set(dips[:, 0].astype(int)) == {2}
    assert 0 not in dips[:, 1] and len(pts[2]) - 1 not in dips[:, 1]  # the bonded ends are held
    assert dips[:, 2].max() < -rp.substrate_tol


def test_section_heights_count_the_thickness_and_the_width_of_a_rolled_section():
    t, w = 0.1, 4.0
    p = np.zeros((1, 3))
    flat = np.eye(3)[None][:, :, [0, 1, 2]] * np.array([-1.0, 1.0, 1.0])  # e1 = -X
    assert section_heights(p, flat, np.array([w]), t)[0] == pytest.approx(0.0)
    a = math.radians(10.0)  # rolled about its axis Z: e2 gains an X component
    R = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]])
    rolled = (R @ flat[0])[None]
    h = section_heights(p + np.array([[0.2, 0.0, 0.0]]), rolled, np.array([w]), t)[0]
    expect = 0.2 - 0.5 * t * math.cos(a) - 0.5 * w * math.sin(a) + 0.5 * t
    assert h == pytest.approx(expect) and h < 0.0


def _strip(centre, axis, e2, w, n=10, length=10.0):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    e2 = np.asarray(e2, float) / np.linalg.norm(e2)
    s = np.linspace(-0.5 * length, 0.5 * length, n + 1)
    pts = np.asarray(centre, float) + s[:, None] * axis
    T = np.tile(np.column_stack([np.cross(e2, axis), e2, axis]), (n + 1, 1, 1))
    return pts, T, np.full(n + 1, w), s - s[0]


def _contacts(strips, **kw):
    pts, tri, wid, arc = zip(*strips, strict=True)
    return ribbon_contacts(list(pts), list(tri), list(wid), list(arc), 0.1, joints=[], **kw)


def test_contact_flag_fires_on_stacked_and_crossing_strips_and_not_apart():
    t = 0.1
    a = _strip((0, 0, 0), (0, 0, 1), (0, 1, 0), 2.0)
    # B across A, face to face, half a thickness above: the plates overlap
    assert len(_contacts([a, _strip((0.5 * t, 0, 0), (0, 1, 0), (0, 0, 1), 2.0)])) > 0
    # two thicknesses above: apart
    assert len(_contacts([a, _strip((2 * t, 0, 0), (0, 1, 0), (0, 0, 1), 2.0)])) == 0
    # B standing across A (its plane X-Y), piercing it: distance 0
    c = _contacts([a, _strip((0, 0, 0.3), (0, 1, 0), (1, 0, 0), 2.0)])
    assert len(c) > 0 and c[:, 4].min() == 0.0
    # side by side, edges overlapping by half a thickness: meeting edge to edge
    # (within the allowance of one thickness), not contact; without it, contact
    side = _strip((0, 2.0 - 0.5 * t, 0), (0, 0, 1), (0, 1, 0), 2.0)
    assert len(_contacts([a, side])) == 0
    assert len(_contacts([a, side], edge_allowance=0.0)) > 0


def test_triangle_distance_against_closed_forms():
    A = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    B = A + np.array([0.2, 0.2, 0.7])  # parallel, above: the vertical gap
    d, u = triangle_distance(A, B)
    assert d[0] == pytest.approx(0.7) and abs(u[0, 2]) == pytest.approx(1.0)
    B = np.array([[[2, 0, 0], [3, 0, 0], [2, 1, 0]]], float)  # coplanar, 1 apart along X
    assert triangle_distance(A, B)[0][0] == pytest.approx(1.0)
    B = np.array([[[0.2, 0.2, -1], [0.2, 0.2, 1], [0.3, 5, 0]]], float)  # pierces A
    assert triangle_distance(A, B)[0][0] == 0.0


def test_contact_flag_fires_when_a_ribbon_is_turned_onto_its_neighbour(hemi):
    _, _, rp = hemi
    pts, tri, arcs, held = _final(rp)
    _, c0 = state_flags(pts, tri, rp.width, arcs, rp.thickness, held, rp.substrate_tol)
    assert len(c0) == 0
    # ribbon 2 turned about X through O by a quarter of the spacing (pi / 8 / 4) towards ribbon 1
    o = pts[0][30].copy()
    for sign in (1.0, -1.0):
        a = sign * math.pi / 32
        R = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        moved = list(pts)
        moved[1] = (pts[1] - o) @ R.T + o
        turned = list(tri)
        turned[1] = np.einsum("ij,njk->nik", R, tri[1])
        _, c = state_flags(moved, turned, rp.width, arcs, rp.thickness, held, rp.substrate_tol)
        pairs = {tuple(sorted((int(x), int(y)))) for x, y in c[:, [0, 2]]}
        assert len(pairs) == 1 and pairs <= {(0, 1), (1, 2)}


def test_the_states_round_trip_through_json(hemi):
    _, _, rp = hemi
    back = ReleasePath.from_document(json.loads(json.dumps(rp.to_document())))
    np.testing.assert_array_equal(back.fractions, rp.fractions)
    for name in ("points", "triads", "strain", "height", "width"):
        for x, y in zip(getattr(back, name), getattr(rp, name), strict=True):
            np.testing.assert_array_equal(x, y)
    assert back.interp_tol == rp.interp_tol and back.thickness == rp.thickness
    assert [len(d) for d in back.dips] == [len(d) for d in rp.dips]
    with pytest.raises(StudioInputError, match="format"):
        ReleasePath.from_document({"format": "something else"})
    doc = rp.to_document()
    del doc["states"][3]["ribbons"][0]["strain"]
    with pytest.raises(StudioInputError, match="release path: missing or malformed"):
        ReleasePath.from_document(doc)


def test_a_caged_framework_path_is_all_its_ribbons():
    doc = load_source("ellipsoid")
    rp = release_path(doc, max_rounds=0)
    sim = simulate(doc)
    assert len(rp.points) == len(sim.ribbons) == 8
    for k, r in enumerate(sim.ribbons):
        np.testing.assert_allclose(rp.points[k][-1], r.points, atol=1e-8)
    assert rp.contact_fractions.size == 0 and rp.dip_fractions.size == 0
    assert rp.solves == 1 and rp.unresolved == 0  # every midpoint met at the first solve


def test_cancel_and_bad_spacing_are_one_line_refusals():
    from studio.assembly.path_states import ReleaseCancelled

    with pytest.raises(ReleaseCancelled, match="cancelled"):
        release_path(load_source("hemisphere"), cancel=lambda: True)
    with pytest.raises(StudioInputError, match="spacing"):
        release_path(load_source("hemisphere"), spacing=0.0)


def test_the_dip_flag_fires_on_a_real_path_the_sliced_arch():
    # its two outer slices roll at their bonded ends: the edge of the wide
    # section at the first node past each end lies under the substrate
    rp = release_path(load_source("arch"), max_rounds=0)
    assert rp.dip_fractions.size == rp.n_states - 1  # every fraction but the flat one
    last = rp.dips[-1]
    assert set(last[:, 0].astype(int)) == {0, 6}
    n = len(rp.points[0][-1])
    assert set(last[:, 1].astype(int)) == {1, n - 2}
    assert -0.5 < last[:, 2].min() < -0.2  # mm
    # the centroids themselves stay above it (the solver enforces that): it is the width
    assert min(p[:, :, 0].min() for p in rp.points) > -rp.substrate_tol


def test_a_stated_tolerance_and_spacing_are_kept():
    doc = load_source("hemisphere")
    rp = release_path(doc, spacing=0.25, interp_tol=0.02)
    assert rp.interp_tol == 0.02 and rp.lead == 0.5
    assert {0.25, 0.5, 0.75} <= set(rp.fractions.tolist())
    assert rp.interp_error <= 0.02
    assert rp.n_states > 5  # a tighter tolerance keeps more midpoints

