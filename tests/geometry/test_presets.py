"""Every preset of the paper: loads, sound normals, tangency, sizes, specs."""

import json

import numpy as np
import pytest

from studio.geometry import (
    ParametricSurface,
    PresetError,
    list_presets,
    load_preset,
    preset_info,
    preset_names,
    surface_from_spec,
)
from studio.geometry.presets import presets_dir

NAMES = [
    "hemisphere",
    "paraboloid",
    "sinusoid",
    "drum",
    "ellipsoid",
    "ellipsoid-printed",
    "caged-23",
    "caged-24",
    "arch",
    "general-26",
    "general-27",
    "general-28",
    "general-29",
]
PAPER = {
    "hemisphere": (13, "central", 0.04, "="),
    "paraboloid": (14, "central", 0.03, "<"),
    "sinusoid": (15, "central", 0.03, "<"),
    "drum": (18, "central", 0.0524, "="),
    "ellipsoid": (22, "caged", 0.0307, "="),
    "ellipsoid-printed": (22, "caged", 0.0307, "="),
    "caged-23": (23, "caged", 0.0852, "="),
    "caged-24": (24, "caged", 0.0408, "="),
    "arch": (25, "general", 0.06, "<"),
    "general-26": (26, "general", 0.06, "<"),
    "general-27": (27, "general", 0.06, "<"),
    "general-28": (28, "general", 0.06, "<"),
    "general-29": (29, "general", 0.06, "<"),
}


@pytest.fixture(scope="module", params=NAMES)
def preset(request):
    return request.param, load_preset(request.param)


def _interior_points(surface, n=60, seed=3, reach=0.9):
    """Random (y, z) well inside D (on rays from O, up to ``reach`` of the rim)."""
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, n)
    rim = surface.rim_points(ang)
    c = surface.domain.center
    s = reach * np.sqrt(rng.uniform(0.02, 1.0, n))[:, None]
    p = c + s * (rim - c)
    keep = np.isfinite(surface.lift(p[:, 0], p[:, 1]))
    return p[keep, 0], p[keep, 1]


def test_the_list():
    assert preset_names() == NAMES
    infos = list_presets()
    assert [i.name for i in infos] == NAMES
    for info in infos:
        eq, strategy, value, bound = PAPER[info.name]
        assert (info.equation, info.strategy) == (eq, strategy)
        assert (info.paper_error.value, info.paper_error.bound) == (value, bound)
        assert info.title and info.equation_text and info.kind == info.spec["kind"]
        assert info.path.parent == presets_dir()


def test_unknown_preset_lists_the_known_names():
    with pytest.raises(PresetError) as info:
        load_preset("dome")
    msg = str(info.value)
    assert "unknown preset 'dome'" in msg
    for name in NAMES:
        assert name in msg
    with pytest.raises(LookupError):
        preset_info("dome")


def test_files_are_plain_json_named_after_the_preset():
    for path in sorted(presets_dir().glob("*.json")):
        data = json.loads(path.read_text())
        assert data["name"] == path.stem
        assert set(data) >= {
            "name",
            "title",
            "equation",
            "equation_text",
            "strategy",
            "paper_error",
            "surface",
        }


def test_loads_in_mm_with_a_comparable_size(preset):
    name, s = preset
    assert s.name == name
    y0, y1, z0, z1 = s.domain.bounds
    X, _, _ = s.grid(24)
    height = np.nanmax(X)
    half = max(y1 - y0, z1 - z0) / 2
    assert 20 <= half <= 30, (name, half)  # comparable with the hemisphere, r = 25 mm
    assert 5 <= height <= 30, (name, height)


def test_grid_is_finite(preset):
    name, s = preset
    X, Y, Z = s.grid(20)
    assert X.shape == Y.shape == Z.shape and X.ndim == 2
    assert np.all(np.isfinite(X)) and np.all(np.isfinite(Y)) and np.all(np.isfinite(Z)), name
    assert np.all(X >= -1e-9), name


def test_normals_are_unit_and_point_down_at_the_apex(preset):
    name, s = preset
    y, z = _interior_points(s)
    n = s.normal(s.points(y, z))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    # graphs over YZ seen from +X: e1 . X <= 0 everywhere inside
    assert np.all(n[:, 0] < 0), name
    X, Y, Z = s.grid(40)
    k = np.unravel_index(np.nanargmax(X), X.shape)
    apex = np.array([[X[k], Y[k], Z[k]]])
    e1 = s.normal(apex)[0]
    assert e1[0] < 0, (name, e1)
    on_edge = k[0] in (0, X.shape[0] - 1) or k[1] in (0, X.shape[1] - 1)
    if isinstance(s, ParametricSurface) and on_edge:
        return  # the highest point is on a free edge (eq. 29): no apex with a level tangent
    assert e1[0] < -0.9, (name, e1)


def test_normal_is_orthogonal_to_the_lifts_tangents(preset):
    name, s = preset
    y, z = _interior_points(s, reach=0.8)
    h = 1e-5 * s.size()
    xy = (s.lift(y + h, z) - s.lift(y - h, z)) / (2 * h)
    xz = (s.lift(y, z + h) - s.lift(y, z - h)) / (2 * h)
    ty = np.column_stack([xy, np.ones_like(y), np.zeros_like(y)])
    tz = np.column_stack([xz, np.zeros_like(y), np.ones_like(y)])
    ty /= np.linalg.norm(ty, axis=1)[:, None]
    tz /= np.linalg.norm(tz, axis=1)[:, None]
    p = s.points(y, z)
    n = s.normal(p)
    assert np.max(np.abs(np.einsum("ij,ij->i", n, ty))) < 1e-6, name
    assert np.max(np.abs(np.einsum("ij,ij->i", n, tz))) < 1e-6, name
    if hasattr(s, "grad"):
        g = s.grad(p)
        g /= np.linalg.norm(g, axis=1)[:, None]
        np.testing.assert_allclose(-g, n, atol=1e-12)
        assert np.max(np.abs(np.einsum("ij,ij->i", g, ty))) < 1e-6, name
        np.testing.assert_allclose(s.F(p), 0.0, atol=1e-10)


def test_hessian_matches_differences_of_the_gradient(preset):
    name, s = preset
    if not hasattr(s, "hessian"):
        pytest.skip("parametric")
    y, z = _interior_points(s, n=20, reach=0.8)
    p = s.points(y, z)
    H = s.hessian(p)
    assert H.shape == (len(p), 3, 3)
    np.testing.assert_allclose(H, np.swapaxes(H, 1, 2), atol=1e-14)
    h = 1e-5 * s.size()
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        col = (s.grad(p + e) - s.grad(p - e)) / (2 * h)
        np.testing.assert_allclose(H[:, :, j], col, rtol=1e-5, atol=1e-7 * np.max(np.abs(H)))


def test_rim_points_are_on_the_boundary(preset):
    name, s = preset
    d = s.domain
    assert d.area > 0 and len(d.boundary) >= 300
    ang = np.linspace(0, 2 * np.pi, 25)
    rim = s.rim_points(ang)
    c = d.center
    # just inside: on D; just outside: not
    inner = c + (1 - 1e-6) * (rim - c)
    outer = c + (1 + 1e-3) * (rim - c)
    assert np.all(np.isfinite(s.lift(inner[:, 0], inner[:, 1]))), name
    inside = c + (1 - 1e-3) * (rim - c)  # the polygon's chords cut the rim slightly
    assert np.all(d.contains(inside[:, 0], inside[:, 1])), name
    assert not np.any(
        d.contains(outer[:, 0], outer[:, 1]) & np.isfinite(s.lift(outer[:, 0], outer[:, 1]))
    ), name
    np.testing.assert_allclose(s.rim_point(ang[3]), rim[3], rtol=0, atol=1e-12 * s.size())


def test_spec_round_trip(preset):
    name, s = preset
    spec = s.spec()
    text = json.dumps(spec)
    back = surface_from_spec(json.loads(text))
    assert type(back) is type(s)
    assert back.spec() == spec
    y, z = _interior_points(s, n=30)
    np.testing.assert_array_equal(back.lift(y, z), s.lift(y, z))


def test_scale_override():
    s = load_preset("paraboloid", scale=10.0)
    assert s.lift(0.0, 0.0) == pytest.approx(5.0)
    np.testing.assert_allclose(s.rim_point(0.0), [10.0, 0.0], atol=1e-12)


def test_symmetry_flags():
    for name in ("hemisphere", "paraboloid", "sinusoid", "drum"):
        s = load_preset(name)
        assert s.is_revolution(), name
        assert s.rotational_symmetry_order() % 16 == 0, name
    for name in ("ellipsoid", "caged-23", "arch", "general-26", "general-28"):
        s = load_preset(name)
        assert not s.is_revolution()
        assert s.rotational_symmetry_order() == 2, name
    for name in ("caged-24", "general-27", "general-29"):
        assert load_preset(name).rotational_symmetry_order() == 1, name


# --- analytic checks of individual presets ------------------------------------------


def test_paraboloid_sinusoid_drum_lifts():
    rng = np.random.default_rng(5)
    r, th = rng.uniform(0, 0.999, 200), rng.uniform(0, 2 * np.pi, 200)
    for name, R, f in [
        ("paraboloid", 25.0, lambda rho: 25 * (1 - rho**2) / 2),
        ("sinusoid", 25.0, lambda rho: 25 * (1 + np.cos(np.pi * rho)) / 2),
        ("drum", 14.5 * np.sqrt(3), lambda rho: 14.5 * (1 - (np.sqrt(3) * rho) ** 4 / 9)),
    ]:
        s = load_preset(name)
        y, z = R * r * np.cos(th), R * r * np.sin(th)
        np.testing.assert_allclose(s.lift(y, z), f(r), rtol=1e-12, atol=1e-12 * R)
        np.testing.assert_allclose(
            s.rim_point(0.7), R * np.array([np.cos(0.7), np.sin(0.7)]), atol=1e-12 * R
        )


def test_sinusoid_axis_normal_and_curvature():
    s = load_preset("sinusoid")
    p = s.points(0.0, 0.0)
    np.testing.assert_array_equal(s.normal(p), [[-1.0, 0.0, 0.0]])
    # F = 2x - cos(pi rho) - 1 with rho = |(y, z)| / 25: F_yy = pi^2 / 25^2
    H = s.hessian(p)[0]
    np.testing.assert_allclose(np.diag(H), [0, np.pi**2 / 625, np.pi**2 / 625], rtol=1e-8)


def test_ellipsoid_readings():
    s = load_preset("ellipsoid")
    np.testing.assert_allclose(s.lift(0.0, 0.0), 10.0)
    np.testing.assert_allclose(s.lift(9.0, 0.0), 10 * np.sqrt(1 - 0.36), rtol=1e-13)
    printed = load_preset("ellipsoid-printed")
    np.testing.assert_allclose(printed.lift(9.0, 0.0), 20 * (1 - 0.36), rtol=1e-13)
    np.testing.assert_allclose(printed.rim_point(np.pi / 2), [0.0, 25.0], atol=1e-12)


def test_caged_24_is_the_lobe():
    s = load_preset("caged-24")
    u = lambda z: z / 16 - 1.5  # noqa: E731
    radius = lambda z: 16 * np.sqrt(3) / 2 * np.abs(u(z) ** 3 / 9 - u(z))  # noqa: E731
    np.testing.assert_allclose(s.lift(0.0, 0.0), radius(0.0), rtol=1e-13)
    np.testing.assert_allclose(s.rim_point(np.pi / 2), [0.0, 24.0], atol=1e-11)
    np.testing.assert_allclose(s.rim_point(-np.pi / 2), [0.0, -24.0], atol=1e-11)
    np.testing.assert_allclose(s.rim_point(0.0), [radius(0.0), 0.0], atol=1e-11)
    assert np.isnan(s.lift(0.0, 30.0))  # the second lobe is not part of D


def test_arch_ends_in_the_air():
    s = load_preset("arch")
    np.testing.assert_allclose(s.rim_point(0.0), [16.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(s.lift(16.0, 0.0), 8.0, rtol=1e-12)  # end semicircle r = 0.5
    np.testing.assert_allclose(s.lift(0.0, 0.0), 24.0, rtol=1e-13)
    n = s.normal(np.array([[8.0, 16.0, 0.0]]))  # vertical end: grad has an infinite component
    np.testing.assert_allclose(n, [[0.0, -1.0, 0.0]], atol=1e-12)


def test_general_28_stands_on_f_equal_zero():
    s = load_preset("general-28")

    def f(y, z):
        return (
            0.9
            - 2.1 * y**2
            - 0.06 * y * z
            - 0.9 * z**2
            + 2.35 * y**4
            - 1.6 * y**3 * z
            + 1.03 * y**2 * z**2
        )

    rim = s.rim_points(np.linspace(0, 2 * np.pi, 40)) / 25
    on_edge = np.isclose(np.abs(rim[:, 0]), 0.5, atol=1e-12)
    np.testing.assert_allclose(f(rim[~on_edge, 0], rim[~on_edge, 1]), 0.0, atol=1e-12)
    assert on_edge.any() and (~on_edge).any()


def test_parametric_presets():
    s = load_preset("general-26")
    assert isinstance(s, ParametricSurface) and s.is_graph
    X, Y, Z = s.grid(60, 80)
    assert X.shape == (60, 80) and np.all(np.isfinite(X + Y + Z))
    # the platform edges beta = 0, pi are on x = 0; the free edges alpha = +-pi/3 are not
    assert np.allclose(X[:, 0], 0.0, atol=1e-12) and np.allclose(X[:, -1], 0.0, atol=1e-12)
    assert np.all(X[0, 1:-1] > 0)
    a, b = np.meshgrid(np.linspace(-1, 1, 7), np.linspace(0.2, 2.9, 7))
    P = s.evaluate(a, b)
    np.testing.assert_allclose(s.lift(P[..., 1], P[..., 2]), P[..., 0], atol=1e-10)
    A, B = s.parameters_of(P[..., 1], P[..., 2])
    np.testing.assert_allclose(A, a, atol=1e-9)
    np.testing.assert_allclose(B, b, atol=1e-9)

    c23 = load_preset("caged-23")
    rim = c23.rim_points(np.linspace(0, 2 * np.pi, 50))
    np.testing.assert_allclose((rim[:, 0] / 18) ** 2 + (rim[:, 1] / 18) ** 2 / 2, 1.0, atol=1e-12)

    c29 = load_preset("general-29")
    assert c29.periodic == (True, False)
    d = c29.domain
    # an annulus: the inner ellipse (t = 1) is a hole
    assert not d.contains(-2 * 16 / 8, 0.0)
    assert d.contains(-16 * 2.5 / 8 - 3, 0.0) or d.contains(16 * 2 / 8 + 1, 0.0)
    ring = np.pi * (3 / 8) * (1 / 2) * (9 - 1) * 16**2
    assert abs(d.area - ring) < 2e-3 * ring


def test_cli_lists_the_presets(capsys):
    from studio.cli import main

    assert main(["presets", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == NAMES
    hemi = rows[0]
    assert hemi["equation"] == 13 and hemi["strategy"] == "central"
    assert hemi["size_mm"] == {"y": [-25.0, 25.0], "z": [-25.0, 25.0], "height": 25.0}
    assert hemi["paper_error"] == {"value": 0.04, "bound": "="}
    assert main(["presets"]) == 0
    table = capsys.readouterr().out
    assert "general-29" in table and "< 6.00 %" in table and "5.24 %" in table
