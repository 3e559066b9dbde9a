"""The surface kinds on their own: revolution, explicit, implicit options,
parametric inversion, domains, specs and their error messages."""

import pickle

import numpy as np
import pytest

from studio.geometry import (
    Domain,
    ExplicitSurface,
    ExpressionError,
    ImplicitSurface,
    ParametricSurface,
    RevolutionSurface,
    SurfaceError,
    load_preset,
    surface_from_spec,
)

# --- revolution ----------------------------------------------------------------------


def _paraboloid_points(n):
    rho = np.linspace(0.0, 25.0, n)
    return np.column_stack([rho, 12.5 * (1 - (rho / 25) ** 2)])


def test_revolution_reproduces_the_paraboloid_exactly():
    rev = RevolutionSurface(_paraboloid_points(4))
    par = load_preset("paraboloid")
    rng = np.random.default_rng(2)
    r, th = 25 * np.sqrt(rng.uniform(0, 0.998, 300)), rng.uniform(0, 2 * np.pi, 300)
    y, z = r * np.cos(th), r * np.sin(th)
    np.testing.assert_allclose(rev.lift(y, z), par.lift(y, z), rtol=1e-12, atol=1e-12)
    p = rev.points(y, z)
    np.testing.assert_allclose(rev.normal(p), par.normal(p), atol=1e-12)
    # same F up to the factor: paraboloid F = 2x/25 + ... ; revolution F = (x - g)/scale
    g_rev, g_par = rev.grad(p), par.grad(p)
    np.testing.assert_allclose(g_rev / g_rev[:, :1], g_par / g_par[:, :1], atol=1e-12)
    H_rev, H_par = rev.hessian(p), par.hessian(p)
    np.testing.assert_allclose(H_rev / g_rev[:, :1, None], H_par / g_par[:, :1, None], atol=1e-12)
    np.testing.assert_allclose(rev.rim_point(1.0), 25 * np.array([np.cos(1.0), np.sin(1.0)]))
    assert np.isnan(rev.lift(25.01, 0.0))


def test_revolution_on_the_axis():
    rev = RevolutionSurface(_paraboloid_points(5))
    p = np.array([[12.5, 0.0, 0.0], [12.5, 1e-12, 0.0]])
    np.testing.assert_allclose(rev.normal(p), [[-1, 0, 0], [-1, 0, 0]], atol=1e-12)
    g2 = -2 * 12.5 / 625  # g''(0) of the paraboloid profile
    np.testing.assert_allclose(rev.hessian(p)[0], np.diag([0, -g2, -g2]), atol=1e-14)


def test_revolution_approximates_the_sinusoid():
    rho = np.linspace(0, 25, 13)
    pts = np.column_stack([rho, 12.5 * (1 + np.cos(np.pi * rho / 25))])
    rev = RevolutionSurface(pts)
    sin = load_preset("sinusoid")
    y = np.linspace(0, 24.9, 50)
    np.testing.assert_allclose(rev.lift(y, 0 * y), sin.lift(y, 0 * y), atol=2e-3 * 25)
    assert rev.is_revolution() and rev.rotational_symmetry_order() == 64


def test_revolution_scale_and_spec():
    rev = RevolutionSurface([[0, 1.0], [0.5, 0.75], [1, 0]], scale=20.0, name="dome")
    assert rev.lift(0.0, 0.0) == pytest.approx(20.0)
    assert rev.rim_radius == 20.0
    back = surface_from_spec(rev.spec())
    assert back.spec() == rev.spec() and back.name == "dome"


@pytest.mark.parametrize(
    "points, words",
    [
        ([[0, 5], [10, 0]], "at least 3 control points, got 2"),
        ([[1, 5], [5, 3], [10, 0]], "first control point must lie on the axis"),
        ([[0, 5], [6, 3], [4, 2], [10, 0]], "control point 3 (rho = 4) must lie beyond"),
        ([[0, 5], [5, 3], [10, 1]], "must lie on the platform (x = 0), got x = 1"),
        ([[0, 5], [5, -1], [10, 0]], "control point 2 has x = -1"),
        ([[0, 5], [5, 5], [6, 0.1], [10, 0]], "dips to x ="),
        ([[0, 5, 1], [5, 3, 1], [10, 0, 1]], "[rho, x] pairs"),
        ("abc", "[rho, x] pairs"),
        ([[0, 5], [5, float("nan")], [10, 0]], "finite"),
    ],
)
def test_revolution_validation(points, words):
    with pytest.raises(SurfaceError) as info:
        RevolutionSurface(points)
    assert words in str(info.value)


# --- explicit ------------------------------------------------------------------------


def test_explicit_dome_in_mm():
    s = ExplicitSurface("20 - (y^2 + z^2)/30", [-24, 24], [-24, 24])
    r = np.sqrt(600.0)
    np.testing.assert_allclose(
        s.rim_point(0.3), r * np.array([np.cos(0.3), np.sin(0.3)]), atol=1e-11
    )
    assert s.lift(0.0, 0.0) == 20.0
    assert np.isnan(s.lift(24.0, 24.0))
    p = s.points([3.0], [4.0])
    np.testing.assert_allclose(s.grad(p), [[1.0, 6 / 30, 8 / 30]])
    np.testing.assert_allclose(s.hessian(p)[0], np.diag([0, 1 / 15, 1 / 15]))
    assert s.normal(s.points(0.0, 0.0))[0, 0] == -1.0


def test_explicit_without_clipping_is_the_rectangle():
    s = ExplicitSurface("1 + 0*y", [-1, 2], [-3, 1], scale=10, clip_to_platform=False)
    assert s.domain.bounds == pytest.approx((-10, 20, -30, 10), abs=1e-9)
    np.testing.assert_allclose(s.domain.center, [5.0, -10.0])
    np.testing.assert_allclose(s.rim_point(0.0), [20.0, -10.0], atol=1e-12)


# --- implicit options ------------------------------------------------------------------


def test_implicit_below_the_platform():
    s = ImplicitSurface("x^2 + y^2 + z^2 - 1", side="x < 0", scale=10)
    assert s.lift(0.0, 0.0) == pytest.approx(-10.0)
    np.testing.assert_allclose(s.normal(s.points(0.0, 0.0)), [[1.0, 0, 0]])
    s2 = ImplicitSurface("x^2 + y^2 + z^2 - 1", side="0 < x", scale=10)
    assert s2.lift(0.0, 0.0) == pytest.approx(10.0)


def test_implicit_region_and_center():
    s = ImplicitSurface(
        "x + y^2 + z^2 - 4", region=["y >= 0", "y^2 + z^2 <= 1"], center=(0.5, 0.0), scale=1
    )
    np.testing.assert_allclose(s.rim_point(0.0), [1.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(s.rim_point(np.pi), [0.0, 0.0], atol=1e-14)
    assert np.isnan(s.lift(-0.1, 0.0))
    assert s.spec()["region"] == ["y >= 0", "y^2 + z^2 <= 1"]


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"F_text": "1 - x - y^2 - z^2"}, "write F so that F < 0 inside"),
        ({"F_text": "y^2 + z^2 - 1"}, "does not depend on x"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "side": "y > 0"}, "must bound x"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "side": "x"}, "one comparison"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "side": "x == 0"}, "not '=='"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "side": "x > 2*q"}, "unknown name 'q'"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "scale": -1}, "scale must be positive"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "scale": "big"}, "unknown name 'big'"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "region": "x < 1"}, "unknown name 'x'"),
        ({"F_text": "x^2 + open(y)"}, "unknown name 'open' at column 7"),
        ({"F_text": "x + y^2 + z^2 - 4", "center": (5, 5)}, "is not in the domain"),
        ({"F_text": "x - 1 + 0*y"}, "never leaves D"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "region": 5}, "region must be an inequality"),
        ({"F_text": "x^2 + y^2 + z^2 - 1", "side": ["x > 0"]}, "must be text like 'x > 0'"),
    ],
)
def test_implicit_errors(kwargs, words):
    with pytest.raises(SurfaceError) as info:
        s = ImplicitSurface(**kwargs)
        s.domain  # noqa: B018
    assert words in str(info.value)


def test_region_error_columns_point_into_the_inequality():
    with pytest.raises(ExpressionError) as info:
        ImplicitSurface("x^2 + y^2 + z^2 - 1", region="y^2 + w <= 1")
    assert info.value.column == 7 and info.value.token == "w"


def test_surfaces_pickle():
    for s in (
        load_preset("hemisphere"),
        load_preset("caged-23"),
        load_preset("general-28"),
        RevolutionSurface(_paraboloid_points(4)),
    ):
        back = pickle.loads(pickle.dumps(s))
        assert back.lift(1.0, 2.0) == s.lift(1.0, 2.0)


# --- parametric ------------------------------------------------------------------------


def test_parametric_hemisphere_matches_the_implicit_one():
    s = ParametricSurface(
        "25*cos(alpha)",
        "25*sin(alpha)*cos(beta)",
        "25*sin(alpha)*sin(beta)",
        [0, "pi/2"],
        [0, "2*pi"],
    )
    h = load_preset("hemisphere")
    assert s.is_graph and s.periodic == (False, True)
    np.testing.assert_allclose(s.domain.center, [0, 0], atol=1e-9)
    rng = np.random.default_rng(4)
    r, th = 25 * np.sqrt(rng.uniform(0, 0.99, 300)), rng.uniform(0, 2 * np.pi, 300)
    y, z = r * np.cos(th), r * np.sin(th)
    np.testing.assert_allclose(s.lift(y, z), h.lift(y, z), rtol=1e-10)
    p = h.points(y, z)
    np.testing.assert_allclose(s.normal(p), h.normal(p), atol=1e-9)
    for a in (0.0, 0.4, 2.0, -2.5):
        np.testing.assert_allclose(
            s.rim_point(a), 25 * np.array([np.cos(a), np.sin(a)]), atol=1e-12 * 25
        )
    # at the pole (alpha = 0) the cross product vanishes: the normal is the limit
    np.testing.assert_allclose(s.normal_at(0.0, 1.0), [-1.0, 0.0, 0.0], atol=1e-6)
    assert s.is_revolution(tol=1e-8)


def test_parametric_not_a_graph():
    # a full sphere: its two halves project onto the same disc
    s = ParametricSurface(
        "cos(alpha)",
        "sin(alpha)*cos(beta)",
        "sin(alpha)*sin(beta)",
        [0.1, 3.0],
        [0, "2*pi"],
        scale=10,
    )
    assert not s.is_graph
    with pytest.raises(SurfaceError, match="not a graph over the YZ plane"):
        s.lift(0.0, 0.0)
    n = s.normal(s.evaluate([0.5, 2.5], [1.0, 1.0]))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(n, -s.evaluate([0.5, 2.5], [1.0, 1.0]) / 10, atol=1e-8)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"alpha_range": [1, 0]}, "alpha_range must have low < high"),
        ({"alpha_range": [0]}, "alpha_range must be a pair"),
        ({"beta_range": ["0", "pi*"]}, "beta_range[1]"),
        ({"x_text": "sqrt(alpha - 1)"}, "not defined at alpha"),
        ({"x_text": "cos(gamma)"}, "unknown name 'gamma'"),
        ({"y_text": "alpha", "z_text": "2*alpha"}, "projects onto a curve"),
        ({"parameters": ["a", "a"]}, "two different names"),
    ],
)
def test_parametric_errors(kwargs, words):
    base = {
        "x_text": "1 + 0*alpha",
        "y_text": "alpha",
        "z_text": "beta",
        "alpha_range": [0, 1],
        "beta_range": [0, 1],
    }
    base.update(kwargs)
    with pytest.raises(SurfaceError) as info:
        ParametricSurface(**base)
    assert words in str(info.value)


# --- specs -------------------------------------------------------------------------------


SPECS = [
    {"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "side": "x > 0", "scale": 20.0},
    {
        "kind": "explicit",
        "f": "1 - y^2 - z^2",
        "y_range": [-1, 1],
        "z_range": ["-1", "1"],
        "scale": 20.0,
    },
    {
        "kind": "parametric",
        "x": "cos(alpha)",
        "y": "sin(alpha)*cos(beta)",
        "z": "sin(alpha)*sin(beta)",
        "alpha_range": [0, "pi/2"],
        "beta_range": [0, "2*pi"],
        "scale": 20.0,
    },
    {"kind": "revolution", "control_points": [[0, 10], [10, 8], [20, 0]]},
]


@pytest.mark.parametrize("spec", SPECS, ids=[s["kind"] for s in SPECS])
def test_spec_round_trip_for_every_kind(spec):
    s = surface_from_spec(spec)
    assert s.spec() == spec
    again = surface_from_spec(s.spec())
    np.testing.assert_array_equal(again.lift(3.0, 4.0), s.lift(3.0, 4.0))
    assert np.isfinite(s.lift(3.0, 4.0))


@pytest.mark.parametrize(
    "spec, words",
    [
        ({"kind": "torus"}, "unknown surface kind 'torus' (known: implicit, explicit, parametric"),
        ({"F": "x"}, "needs a 'kind'"),
        ([1, 2], "must be a JSON object"),
        ({"kind": "implicit"}, "implicit surface spec is missing 'F'"),
        (
            {"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "sclae": 2},
            "unknown key(s) 'sclae' in implicit surface spec",
        ),
        ({"kind": "explicit", "f": "1", "y_range": [0, 1]}, "missing 'z_range'"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1 +"}, "at the end of the expression"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "scale": True}, "must be a number"),
    ],
)
def test_malformed_specs(spec, words):
    with pytest.raises(SurfaceError) as info:
        surface_from_spec(spec)
    assert words in str(info.value)


# --- domain helpers --------------------------------------------------------------------


def test_domain_clamp_and_distance():
    d = load_preset("hemisphere").domain
    y, z = d.clamp(np.array([0.0, 30.0, -40.0]), np.array([3.0, 0.0, 0.0]))
    np.testing.assert_allclose(y, [0.0, 25.0, -25.0], atol=1e-9)
    np.testing.assert_allclose(z, [3.0, 0.0, 0.0], atol=1e-9)
    dist = d.distance_to_boundary(np.array([0.0, 20.0, 30.0]), np.zeros(3))
    np.testing.assert_allclose(dist, [25.0, 5.0, -5.0], atol=1e-3)
    assert d.bounds == pytest.approx((-25, 25, -25, 25))
    assert d.area == pytest.approx(np.pi * 625, rel=1e-4)


def test_domain_clamp_keeps_inside_points_and_shapes():
    square = Domain(
        boundary=np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]]), center=np.array([0.5, 0.5])
    )
    y, z = square.clamp(np.array([[0.5, 2.0]]), np.array([[0.5, 0.5]]))
    assert y.shape == (1, 2)
    np.testing.assert_allclose(y, [[0.5, 1.0]])
    np.testing.assert_allclose(z, [[0.5, 0.5]])
    qy, qz, dist = square.nearest_boundary_point(-1.0, -1.0)
    assert (float(qy), float(qz)) == (0.0, 0.0) and float(dist) == pytest.approx(np.sqrt(2))
