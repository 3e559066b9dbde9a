"""The fast parametric queries (issue 13, eq. 26) against the reference
Newton they replace, and the assembly plane of a trimmed parametric surface
(eq. 27).

The fast inversion (a plain Newton, warm-started from the previous batch)
must answer what the damped reference Newton answers, to round-off, on every
parametric preset and a typed surface; the float gradient and Hessian of the
centroid ODE must be those of the surface's own normal field.
"""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from studio.geometry import (
    Domain,
    ParametricSurface,
    SurfaceError,
    load_preset,
    surface_from_spec,
)

TYPED = {
    "kind": "parametric",
    "x": "1 - (u^2 + v^2)/3 + 0.1*u*v",
    "y": "u + 0.2*sin(v)",
    "z": "v - 0.1*u^2",
    "alpha_range": [-1, 1],
    "beta_range": [-1.2, 1],
    "parameters": ["u", "v"],
    "scale": 12.0,
}
PARAMETRIC = ["general-26", "general-27", "general-29", "typed"]


def _surface(name):
    return surface_from_spec(TYPED) if name == "typed" else load_preset(name)


def _inside_samples(s, n, seed=3):
    """Parameters strictly inside the rectangle and above the plane, and their points."""
    rng = np.random.default_rng(seed)
    (a0, a1), (b0, b1) = s.alpha_range, s.beta_range
    a = rng.uniform(a0, a1, 4 * n)
    b = rng.uniform(b0, b1, 4 * n)
    P = s.evaluate(a, b)
    keep = P[:, 0] > 1e-6 * s.scale
    return a[keep][:n], b[keep][:n], P[keep][:n]


@pytest.mark.parametrize("name", PARAMETRIC)
def test_the_fast_inversion_answers_what_the_reference_newton_answers(name):
    s = _surface(name)
    _, _, P = _inside_samples(s, 600)
    ty, tz = P[:, 1] / s.scale, P[:, 2] / s.scale
    fast_a, fast_b, todo = s._invert_fast(ty.copy(), tz.copy())
    ref_a, ref_b = s._invert_reference(ty, tz)
    assert not todo.any()  # the fast path answers every interior point itself
    np.testing.assert_allclose(fast_a, ref_a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast_b, ref_b, rtol=0, atol=1e-12)
    # a box around D: the same membership away from D's boundary (the reference
    # also accepts points up to 1e-8 of the size outside it)
    rng = np.random.default_rng(5)
    lo, hi = s.domain.boundary.min(axis=0), s.domain.boundary.max(axis=0)
    pad = 0.2 * (hi - lo)
    y = rng.uniform(lo[0] - pad[0], hi[0] + pad[0], 3000)
    z = rng.uniform(lo[1] - pad[1], hi[1] + pad[1], 3000)
    fa, fb = s._params(y, z, trim=False)
    ra, rb = s._invert_reference(y / s.scale, z / s.scale)
    # untrimmed, D is the image of the rectangle
    _, _, dist = Domain(s._edge_polygon(), s.domain.center).nearest_boundary_point(y, z)
    far = dist > 1e-6 * s.scale
    assert far.sum() > 2500
    assert np.array_equal(np.isnan(fa)[far], np.isnan(ra)[far])
    both = ~np.isnan(fa) & ~np.isnan(ra)
    np.testing.assert_allclose(fa[both], ra[both], atol=1e-12)
    np.testing.assert_allclose(fb[both], rb[both], atol=1e-12)


@pytest.mark.parametrize("name", PARAMETRIC)
def test_lift_and_normal_are_the_surface_s_to_round_off(name):
    s = _surface(name)
    a, b, P = _inside_samples(s, 300)
    np.testing.assert_allclose(s.lift(P[:, 1], P[:, 2]), P[:, 0], rtol=0, atol=1e-12 * s.scale)
    np.testing.assert_allclose(s.normal(P), s.normal_at(a, b), rtol=0, atol=1e-12)


def test_a_warm_batch_gives_the_cold_answer():
    s = load_preset("general-26")
    _, _, P = _inside_samples(s, 200)
    cold = s.parameters_of(P[:, 1], P[:, 2])
    # the same length again, every point moved a little: warm-started
    moved = P[:, 1:] + 1e-3
    warm = s.parameters_of(moved[:, 0], moved[:, 1])
    fresh = pickle.loads(pickle.dumps(s))  # no warm start survives a pickle
    assert getattr(fresh._last, "batch", None) is None
    again = fresh.parameters_of(moved[:, 0], moved[:, 1])
    np.testing.assert_allclose(warm[0], again[0], atol=1e-13)
    np.testing.assert_allclose(warm[1], again[1], atol=1e-13)
    assert np.all(np.isfinite(cold[0]))


@pytest.mark.parametrize("name", PARAMETRIC[:2] + ["typed"])
def test_float_derivatives_are_the_normal_field_s(name):
    s = _surface(name)
    deriv = s.scalar_derivatives()
    assert deriv is not None
    a, b, P = _inside_samples(s, 40, seed=11)
    h = 1e-5 * s.scale
    for p, n_ref in zip(P, s.normal(P), strict=True):
        g, hess = deriv(*p)
        g = np.array(g)
        np.testing.assert_allclose(-g / np.linalg.norm(g), n_ref, atol=1e-12)
        # the Hessian is the gradient's derivative (central differences in y, z)
        gy = (np.array(deriv(p[0], p[1] + h, p[2])[0]) - np.array(deriv(p[0], p[1] - h, p[2])[0]))
        gz = (np.array(deriv(p[0], p[1], p[2] + h)[0]) - np.array(deriv(p[0], p[1], p[2] - h)[0]))
        hxx, hxy, hxz, hyy, hyz, hzz = hess
        assert hxx == hxy == hxz == 0.0
        scale = max(abs(hyy), abs(hyz), abs(hzz), 1e-12)
        np.testing.assert_allclose([hyy, hyz], gy[1:] / (2 * h), atol=1e-6 * scale)
        np.testing.assert_allclose([hyz, hzz], gz[1:] / (2 * h), atol=1e-6 * scale)


def test_float_derivatives_refuse_what_they_cannot_answer():
    s = load_preset("general-26")
    deriv = s.scalar_derivatives()
    with pytest.raises(ArithmeticError):  # far outside D: no parameters near
        deriv(0.0, 1e3, 1e3)
    # a surface that is not a graph offers none (its normal is the nearest point's)
    sphere = ParametricSurface("cos(alpha)", "sin(alpha)*cos(beta)", "sin(alpha)*sin(beta)",
                               [0.1, 3.0], [0, "2*pi"], scale=10)
    assert sphere.scalar_derivatives() is None


# --- the assembly plane (eq. 27) ----------------------------------------------------


def _printed_27(**extra):
    spec = {k: v for k, v in load_preset("general-27").spec().items() if k != "plane"}
    return surface_from_spec({**spec, **extra})


def test_eq_27_stands_on_its_plane_trimmed_and_lowered():
    s = load_preset("general-27")
    printed = _printed_27()
    assert s.trimmed and s.spec()["plane"] == 0.5 and not printed.trimmed
    a, b, P = _inside_samples(printed, 400)
    P0 = P.copy()
    above = P0[:, 0] >= 0.5 * printed.scale
    x = s.lift(P0[:, 1], P0[:, 2])
    np.testing.assert_allclose(x[above], P0[above, 0] - 12.5, atol=1e-11)
    assert np.all(np.isnan(x[~above])) and (~above).any()  # the sliver below the plane is gone
    # the normal continues below the plane (the integrator may step there)
    np.testing.assert_allclose(s.normal(P0 - [12.5, 0, 0]), printed.normal(P0), atol=1e-12)
    # D's boundary: on the plane (x = 0) or on a free edge alpha = -pi/4, pi/6
    c = s.domain.center
    rim = s.domain.boundary
    # an edge image's exact point may round outside the rectangle: 1e-12 inside it
    rim = np.where(np.isfinite(s.lift(rim[:, 0], rim[:, 1]))[:, None], rim,
                   c + (rim - c) * (1 - 1e-12))
    A, B = s.parameters_of(rim[:, 0], rim[:, 1])
    xr = s.lift(rim[:, 0], rim[:, 1])
    assert np.all(np.isfinite(xr))
    on_plane = np.abs(xr) <= 1e-9 * s.scale
    on_edge = (np.abs(A + np.pi / 4) < 1e-8) | (np.abs(A - np.pi / 6) < 1e-8)
    assert np.all(on_plane | on_edge)
    assert on_plane.sum() > 100 and on_edge.sum() > 20
    # the rim on the plane is exact (the Illinois root): a hair outside along
    # the ray is outside D (the free edges keep the form's 1e-9 of a range)
    ang = np.linspace(0.1, 6.2, 25)
    r = s.rim_points(ang)
    inside = c + (r - c) * (1 - 1e-9)
    assert np.isfinite(s.lift(inside[:, 0], inside[:, 1])).all()
    low = np.abs(s.lift(r[:, 0], r[:, 1])) <= 1e-9 * s.scale
    assert low.sum() >= 5
    outside = c + (r[low] - c) * (1 + 1e-9)
    assert not np.isfinite(s.lift(outside[:, 0], outside[:, 1])).any()
    # the drawing grid covers the trimmed surface only, down to the plane
    X, Y, Z = s.grid(20)
    assert np.all(np.isfinite(X)) and X.min() >= 0.0 and X.min() <= 1e-9 * s.scale
    assert json.loads(json.dumps(s.spec())) == s.spec()
    assert surface_from_spec(s.spec()).lift(c[0], c[1]) == s.lift(c[0], c[1])


def test_a_typed_parametric_surface_can_stand_on_a_plane():
    base = {**TYPED, "plane": 0.6}
    s = surface_from_spec(base)
    full = surface_from_spec(TYPED)
    rim = s.domain.boundary
    assert abs(s.domain.area) < abs(full.domain.area)
    x = full.lift(rim[:, 0], rim[:, 1]) - 0.6 * 12.0
    ok = np.isfinite(x)
    assert np.all(x[ok] >= -1e-9 * 12.0)
    assert np.all(np.isfinite(s.grid(12)[0]))


@pytest.mark.parametrize(
    "plane, words",
    [
        ("pi/0", "plane"),
        ("two", "plane"),
        (5.0, "plane 5.0 lies at or above the whole surface"),
        ([0.5], "plane"),
    ],
)
def test_a_bad_plane_is_refused_in_one_line_naming_it(plane, words):
    with pytest.raises(SurfaceError) as info:
        _printed_27(plane=plane)
    msg = str(info.value)
    assert words in msg and "\n" not in msg


def test_a_centre_below_the_plane_is_refused_naming_the_plane():
    with pytest.raises(SurfaceError, match=r"not in D \(below plane 0.5\)") as info:
        _printed_27(plane=0.5, center=[-0.3, 0.85]).domain  # noqa: B018
    assert "\n" not in str(info.value)
