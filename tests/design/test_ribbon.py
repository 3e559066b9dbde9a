"""Ribbon 0 of a central design: target, width, precursor and end loads."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from studio.design.central import CentralDesign
from studio.design.errors import DesignError
from studio.design.ribbons import build_central, build_ribbon0, check_design
from studio.design.validity import repair_points

R = 25.0


@pytest.fixture(scope="module")
def straight(sphere):
    return build_ribbon0(CentralDesign(surface="test", points=((0.0, -R / 2),)), sphere)


@pytest.fixture(scope="module")
def curved_design():
    return CentralDesign(surface="test", points=((6.0, -12.0),))


@pytest.fixture(scope="module")
def curved(sphere, curved_design):
    return build_ribbon0(curved_design, sphere)


def test_default_point_is_the_straight_ribbon(sphere, straight):
    default = build_ribbon0(CentralDesign(surface="test"), sphere)
    assert np.allclose(default.target.points, straight.target.points, atol=1e-12)


def test_straight_target(straight):
    t = straight.target
    assert t.Ls == pytest.approx(math.pi * R, rel=1e-9)
    assert np.allclose(t.S, np.linspace(0.0, math.pi * R, 61), rtol=0, atol=1e-9 * t.Ls)
    assert np.max(np.abs(t.theta)) < 1e-7
    assert np.max(np.abs(t.kappa1)) < 1e-7 / R
    assert np.allclose(t.kappa1_star, 1.0 / R, rtol=1e-9)
    assert np.max(np.abs(t.e1_star - t.e1)) < 1e-9
    assert np.allclose(t.e1, -t.points / R, atol=1e-9)


def test_curved_twist_and_kappa(curved):
    t = curved.target
    assert np.max(np.abs(t.kappa1)) > 1e-3  # really curved
    # eq. 7: kappa1 = kappa1* sin(theta); eq. 5: e1 = cos(theta) e1* + sin(theta) e2*
    assert np.allclose(t.kappa1, t.kappa1_star * np.sin(t.theta), atol=1e-12)
    e2_star = np.cross(t.e3, t.e1_star)
    e1 = np.cos(t.theta)[:, None] * t.e1_star + np.sin(t.theta)[:, None] * e2_star
    assert np.allclose(e1, t.e1, atol=1e-9)
    assert np.allclose(t.kappa1, -t.kappa1[::-1], atol=1e-9 / R)


def test_width_eq8_and_uniform_centre(straight):
    t, n, a = straight.target, 8, 0.05
    rho = np.hypot(t.points[:, 1], t.points[:, 2])
    # nodes 27 and 33 lie on the edge of the held centre, where both cases of
    # eq. 8 agree; 28..32 inside
    centre = np.abs(t.S - t.Ls / 2) < a * t.Ls * (1 - 1e-9)
    assert centre.sum() == 5
    assert np.allclose(t.width[~centre], math.pi * rho[~centre] / n, rtol=1e-9)
    # straight hemisphere ribbon: rho(Ls/2 - a Ls) = r sin(a pi)
    assert np.allclose(t.width[centre], math.pi * R * math.sin(a * math.pi) / n, rtol=1e-9)
    assert t.width[0] == pytest.approx(math.pi * R / n, rel=1e-9)
    assert np.allclose(straight.precursor.width, t.width)


def test_width_variables(sphere, straight):
    d = CentralDesign(surface="test", points=((0.0, -R / 2),), widths=(0.3, 0.6))
    r = build_ribbon0(d, sphere)
    ratio = r.precursor.width / straight.target.width
    assert ratio[0] == pytest.approx(0.3, rel=1e-12)
    assert ratio[15] == pytest.approx(0.6, rel=1e-9)  # S = Ls/4
    assert ratio[30] == pytest.approx(1.0, rel=1e-9)
    assert ratio[45] == pytest.approx(0.6, rel=1e-9)
    assert np.all((ratio >= 0.05 - 1e-12) & (ratio <= 1 + 1e-12))
    with pytest.raises(DesignError, match="widths"):
        CentralDesign(widths=(0.01, 0.5))


def test_thickness_rule(sphere, straight):
    assert straight.precursor.thickness == pytest.approx(math.pi * R / 900, rel=1e-9)
    d = CentralDesign(surface="test", thickness=0.075)
    assert build_ribbon0(d, sphere).precursor.thickness == 0.075
    with pytest.raises(DesignError, match="thickness"):
        CentralDesign(thickness="Ls*900")


def test_straight_precursor(straight):
    p = straight.precursor
    assert np.allclose(p.points[:, :2], 0.0, atol=1e-9)
    assert np.allclose(p.points[:, 2], np.linspace(-math.pi * R / 2, math.pi * R / 2, 61),
                       atol=1e-8)
    assert np.allclose(p.E1, [-1.0, 0.0, 0.0])
    assert np.allclose(p.E3, [0.0, 0.0, 1.0], atol=1e-9)
    assert np.allclose(p.E2, np.cross(p.E3, p.E1))
    assert p.beta == pytest.approx(0.0, abs=1e-12)


def test_precursor_keeps_length_and_in_plane_curvature(curved):
    p, t = curved.precursor, curved.target
    assert np.allclose(p.points[:, 0], 0.0)
    mid = 0.5 * (p.outline_left + p.outline_right)
    assert np.allclose(mid[::20], p.points, atol=1e-12)
    # arc length: Richardson on the polylines at node and outline spacing (ratio 20)
    coarse = np.sum(np.linalg.norm(np.diff(p.points, axis=0), axis=1))
    fine = np.sum(np.linalg.norm(np.diff(mid, axis=0), axis=1))
    assert (400.0 * fine - coarse) / 399.0 == pytest.approx(t.Ls, rel=1e-9)
    # sign: -E3' . E2 = kappa1 with E2 = E3 x E1, E1 = -X: the plane curve's
    # signed curvature (y' z'' - z' y'') must be -kappa1
    h = p.S[1] / 20
    d1 = (mid[2:] - mid[:-2]) / (2 * h)
    d2 = (mid[2:] - 2 * mid[1:-1] + mid[:-2]) / h**2
    k_plane = d1[:, 1] * d2[:, 2] - d1[:, 2] * d2[:, 1]
    assert np.max(np.abs(-k_plane[19::20] - t.kappa1[1:-1])) < 1e-4 / R  # O(h^2) differences
    # the outline is w' wide everywhere
    assert np.allclose(np.linalg.norm(p.outline_left - p.outline_right, axis=1)[::20], p.width)


def test_straight_end_loads(straight):
    L, Rr = straight.ends
    assert (L.name, L.node, Rr.name, Rr.node) == ("L", 0, "R", 60)
    for e, sign in ((L, -1.0), (Rr, 1.0)):
        assert e.incline == pytest.approx(math.pi / 2, abs=1e-9)
        assert e.twist == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(e.target_point, [0.0, 0.0, sign * R], atol=1e-9)
        assert np.allclose(e.precursor_point, [0.0, 0.0, sign * math.pi * R / 2], atol=1e-8)
        # inward by r pi/2 - r along the ribbon axis
        assert np.allclose(e.displacement, [0.0, 0.0, -sign * (math.pi / 2 - 1) * R], atol=1e-8)
    # V = unit(E1 x e1): E1 = -X, e1 = +Z at L and -Z at R
    assert np.allclose(L.axis, [0.0, 1.0, 0.0], atol=1e-9)
    assert np.allclose(Rr.axis, [0.0, -1.0, 0.0], atol=1e-9)
    assert np.allclose(L.rotation, [0.0, math.pi / 2, 0.0], atol=1e-9)


def _frame_after(e, E1, E3):
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(e.rotation)
    return rot.apply(E1), rot.apply(E3)


def test_curved_end_rotation_builds_target_frame(sphere, curved_design):
    """release="frame": the wedge's rotation carries the flat end frame onto the target's."""
    import dataclasses

    curved = build_ribbon0(dataclasses.replace(curved_design, release="frame"), sphere)
    p, t = curved.precursor, curved.target
    assert abs(p.beta) > 1e-3
    for e in curved.ends:
        k = e.node
        E1, E3 = _frame_after(e, p.E1[k], p.E3[k])
        assert np.allclose(E1, t.e1[k], atol=1e-9)
        assert np.allclose(E3, t.e3[k], atol=1e-9)
        assert e.twist == pytest.approx(0.0, abs=1e-9)
        assert np.dot(e.axis, [1.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)  # horizontal
        assert np.allclose(e.displacement, e.target_point - e.precursor_point)
        assert np.allclose(e.precursor_point, p.points[k])


def test_radial_release_moves_each_end_along_its_ray_and_reports_the_twist(curved):
    """The default: ends on their rays from O; the wedge builds the incline
    (E1 onto e1 exactly) and what is left about e1 is the reported twist."""
    from scipy.spatial.transform import Rotation

    p, t = curved.precursor, curved.target
    for e in curved.ends:
        k = e.node
        a, b = e.precursor_point[1:], e.target_point[1:]
        assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-9 * np.dot(a, a) and np.dot(a, b) > 0
        E1, E3 = _frame_after(e, p.E1[k], p.E3[k])
        assert np.allclose(E1, t.e1[k], atol=1e-9)
        tau = np.arctan2(np.dot(np.cross(E3, t.e3[k]), t.e1[k]), np.dot(E3, t.e3[k]))
        assert e.twist == pytest.approx(tau, abs=1e-12)
        assert abs(e.twist) > 1e-3  # a curved ribbon is left a twist the wedge cannot build
        # rotating the flat end tangent about e1 by the twist lands on e3
        assert np.allclose(Rotation.from_rotvec(t.e1[k] * e.twist).apply(E3), t.e3[k],
                           atol=1e-9)


def test_invalid_points(sphere):
    with pytest.raises(DesignError, match=r"sample point A \(30, 0\) lies outside D"):
        build_ribbon0(CentralDesign(surface="test", points=((30.0, 0.0),)), sphere)
    # A on the R side: L, A, O, -A, R doubles back
    with pytest.raises(DesignError, match="cusp|crosses"):
        build_ribbon0(CentralDesign(surface="test", points=((0.0, 12.5),)), sphere)
    with pytest.raises(DesignError, match="crosses itself"):
        pts = ((5.0, -15.0), (-15.0, 5.0), (8.0, 3.0))
        build_ribbon0(CentralDesign(surface="test", points=pts), sphere)
    with pytest.raises(DesignError, match="leaves D"):
        build_ribbon0(CentralDesign(surface="test", points=((-20.0, -5.0), (18.0, -12.0))), sphere)
    assert check_design(CentralDesign(surface="test", points=((-12.0, -2.0),)), sphere) == []


def test_repair_points(sphere):
    fixed = repair_points(((30.0, 0.0), (3.0, -4.0), (0.0, -25.0)), sphere, margin=0.02)
    assert fixed[0] == pytest.approx((24.5, 0.0))
    assert fixed[1] == (3.0, -4.0)
    assert fixed[2] == pytest.approx((0.0, -24.5))
    assert check_design(CentralDesign(surface="test", points=(fixed[2],)), sphere) == []


def test_n_ribbons_are_rotations(sphere, curved_design):
    build = build_central(curved_design, sphere)
    assert len(build.ribbons) == 8
    r0, r2 = build.ribbons[0], build.ribbons[2]
    assert r2.angle == pytest.approx(math.pi / 4)
    # independent: ribbon 0 of the design turned by pi/4 (phi0 and A rotated)
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    (y, z), = curved_design.points
    turned = replace(curved_design, phi0=curved_design.phi0 + math.pi / 4,
                     points=((c * y - s * z, s * y + c * z),))
    other = build_ribbon0(turned, sphere)
    assert np.allclose(r2.target.points, other.target.points, atol=1e-8)
    assert np.allclose(r2.target.e2, other.target.e2, atol=1e-8)
    assert np.allclose(r2.precursor.points, other.precursor.points, atol=1e-7)
    for a, b in zip(r2.ends, other.ends, strict=True):
        assert np.allclose(a.displacement, b.displacement, atol=1e-7)
        assert np.allclose(a.rotation, b.rotation, atol=1e-8)
    assert np.allclose(r2.target.kappa1, r0.target.kappa1)
