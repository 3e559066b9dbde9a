"""The central strategy on the paper's presets (studio.geometry), against
closed-form meridian lengths and rim inclines of the surfaces of revolution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from studio.design.central import CentralDesign
from studio.design.errors import DesignError
from studio.design.ribbons import build_ribbon0
from studio.design.surfaces import resolve_surface


def _meridian(slope, rho_max: float, scale: float) -> float:
    """2 * scale * int_0^rho_max sqrt(1 + x'(rho)^2) d rho (equation units)."""
    val, _ = quad(lambda r: math.sqrt(1.0 + slope(r) ** 2), 0.0, rho_max, epsabs=1e-14,
                  epsrel=1e-13, limit=200)
    return 2.0 * scale * val


# preset -> (straight-ribbon length, rim incline), from the paper's equations
CASES = {
    "hemisphere": (math.pi * 25.0, math.pi / 2),
    # eq. 14: 2x + rho^2 = 1 at 25 mm per unit
    "paraboloid": (_meridian(lambda r: -r, 1.0, 25.0), math.pi / 4),
    # eq. 15: 2x - cos(pi rho) = 1: the rim is horizontal
    "sinusoid": (_meridian(lambda r: -0.5 * math.pi * math.sin(math.pi * r), 1.0, 25.0), 0.0),
    # eq. 18: 9x + rho^4 = 9 at 14.5 mm per unit, rim at rho = sqrt(3)
    "drum": (_meridian(lambda r: -4.0 * r**3 / 9.0, math.sqrt(3.0), 14.5),
             math.atan(4.0 * 3.0**1.5 / 9.0)),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def preset(request):
    name = request.param
    surface = resolve_surface(name)
    return name, surface, build_ribbon0(CentralDesign(surface=name), surface)


def test_straight_ribbon_is_the_meridian(preset):
    name, _, r = preset
    length, incline = CASES[name]
    assert r.Ls == pytest.approx(length, rel=1e-9)
    # a meridian of a surface of revolution is a geodesic in a vertical plane
    assert np.max(np.abs(r.target.kappa1)) < 1e-7 / r.Ls
    # theta is 0 where the meridian bends towards e1 and pi where it bends away
    t = r.target
    expected = np.where(t.kappa2 * t.Ls < -1e-6, math.pi, 0.0)
    assert np.max(np.abs(t.theta - expected)) < 1e-6
    assert np.allclose(r.target.points[:, 1], 0.0, atol=1e-9)
    for e in r.ends:
        assert e.incline == pytest.approx(incline, abs=1e-7)
        assert e.twist == pytest.approx(0.0, abs=1e-9)
        # both ends move inward along the ribbon axis by (Ls/2 - rim radius)
        rim = abs(e.target_point[2])
        assert np.allclose(e.displacement, [0.0, 0.0, -np.sign(e.target_point[2]) *
                                            (length / 2 - rim)], atol=1e-7)


def test_paraboloid_normal_is_analytic():
    surface = resolve_surface("paraboloid")
    r = build_ribbon0(CentralDesign(surface="paraboloid", points=((6.0, -10.0),)), surface)
    X, Y, Z = r.target.points.T
    g = np.column_stack([np.ones_like(Y), Y / 25.0, Z / 25.0])
    assert np.allclose(r.target.e1, -g / np.linalg.norm(g, axis=1, keepdims=True), atol=1e-9)
    assert np.allclose(X, 12.5 * (1.0 - (Y / 25.0) ** 2 - (Z / 25.0) ** 2), atol=1e-9)


@pytest.mark.parametrize("release", ["radial", "frame"])
def test_curved_design_on_every_preset(preset, release):
    name, surface, _ = preset
    rim = float(np.hypot(*surface.rim_point(-math.pi / 2)))
    d = CentralDesign(surface=name, points=((0.2 * rim, -0.5 * rim),), release=release)
    r = build_ribbon0(d, surface)
    t = r.target
    assert np.max(np.abs(t.kappa1)) > 1e-3 / rim
    assert np.allclose(t.kappa1, -t.kappa1[::-1], atol=1e-8 / rim)
    F = np.stack([t.e1, t.e2, t.e3], axis=1)
    assert np.max(np.abs(np.einsum("kij,klj->kil", F, F) - np.eye(3))) < 1e-12
    for e in r.ends:
        assert np.allclose(e.displacement, e.target_point - e.precursor_point)
        if release == "radial":  # each end on the ray from O through its target end
            a, b = e.precursor_point[1:], e.target_point[1:]
            assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-9 * np.dot(a, a)
        if e.incline > 0:
            if release == "frame":
                assert e.twist == pytest.approx(0.0, abs=1e-9)
        else:  # horizontal rim: a flat pad, identity rotation
            assert np.allclose(e.rotation, 0.0) and np.allclose(e.axis, 0.0)


def test_sinusoid_flat_ends_align_the_chord():
    surface = resolve_surface("sinusoid")
    r = build_ribbon0(CentralDesign(surface="sinusoid", points=((5.0, -12.5),)), surface)
    chord_t = r.target.points[-1, 1:] - r.target.points[0, 1:]
    chord_f = r.precursor.points[-1, 1:] - r.precursor.points[0, 1:]
    cross = chord_t[0] * chord_f[1] - chord_t[1] * chord_f[0]
    assert abs(cross) < 1e-9 * np.linalg.norm(chord_t) * np.linalg.norm(chord_f)
    assert np.dot(chord_t, chord_f) > 0


def test_unknown_preset():
    with pytest.raises(DesignError, match="unknown preset 'nope'"):
        resolve_surface("nope")


def test_central_strategy_needs_rotational_symmetry():
    from studio.geometry.spec import surface_from_spec

    # the semi-ellipsoid of eq. 22 is symmetric under a half turn but not a
    # quarter turn (n = 2 ribbons) or an eighth (n = 8)
    spec = {"kind": "implicit", "F": "x/4 + y^2/9 + z^2/25 - 1", "side": "x > 0", "scale": 5.0}
    surface = surface_from_spec(spec)
    for n in (2, 8):
        with pytest.raises(DesignError, match=f"symmetric under rotation by pi/{n} about X; "
                                              "it is not a surface of revolution"):
            build_ribbon0(CentralDesign(surface=spec, n_ribbons=n), surface)
    # a half turn is a symmetry: one ribbon along the long axis builds
    assert build_ribbon0(CentralDesign(surface=spec, n_ribbons=1), surface).Ls > 0


def test_surface_whose_normal_stops_at_the_rim():
    """A drawn generatrix (revolution surface) has no normal beyond the rim: the
    integrator's trial points there are pulled back onto D."""
    from scipy.interpolate import CubicSpline

    from studio.geometry.spec import surface_from_spec

    cp = [[0.0, 10.0], [10.0, 8.0], [20.0, 3.0], [25.0, 0.0]]
    spec = {"kind": "revolution", "control_points": cp}
    r = build_ribbon0(CentralDesign(surface=spec, elements=30), surface_from_spec(spec))
    g = CubicSpline(*np.array(cp).T, bc_type=((1, 0.0), "not-a-knot"))
    dg = g.derivative()
    length = _meridian(lambda rho: float(dg(rho)), 25.0, 1.0)
    assert r.Ls == pytest.approx(length, rel=1e-8)
    for e in r.ends:
        assert e.incline == pytest.approx(math.atan(abs(float(dg(25.0)))), abs=1e-7)
    assert np.max(np.abs(r.target.kappa1)) < 1e-6 / r.Ls


def test_undefined_frenet_normal_is_null_in_the_document():
    """The drum is flat at its apex (x = 1 - rho^4 / 9): kappa1* = 0 there, so
    e1* is undefined; theta is 0 and the document writes null, never NaN."""
    import json

    from studio.design.document import DesignDocument
    from studio.design.output import design_document

    doc = DesignDocument(design=CentralDesign(surface="drum", n_ribbons=2, elements=20))
    out = design_document(doc)
    text = json.dumps(out, allow_nan=False)
    r = json.loads(text)["ribbons"][0]
    assert r["target"]["e1_star"][10] == [None, None, None]
    assert r["target"]["theta"][10] == 0.0
    assert r["target"]["kappa1_star"][10] < 1e-9 / r["length"]
    assert all(v is not None for v in r["target"]["e1_star"][0])
