"""The fast design build equals the reference build.

The fast paths (the centroid ODE's right-hand side from analytic derivatives
evaluated in floats, mirrored ribbons as images of one integration) must
give the same ribbons as the reference paths they replace (the
finite-difference normal stencil, one integration per ribbon) to the
integrator's own tolerance: these tests compare them, each path forced.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import studio.design.caged_build as cb
from studio.design.centroid import (
    MappedLine,
    SurfaceField,
    _ScalarRhs,
    integrate_centroid,
    projection_path,
)
from studio.design.document import load_source
from studio.design.surfaces import _memo, resolve_surface
from studio.geometry.expr import ScalarDomain, compile_expression
from studio.geometry.presets import load_preset

PRESETS = ["hemisphere", "paraboloid", "sinusoid", "drum", "ellipsoid", "caged-23", "caged-24"]
TYPED = {"kind": "explicit", "f": "1 - 0.6*y^2 - 0.3*z^2 + 0.1*sin(2*y)*z",
         "y_range": [-1, 1], "z_range": [-1.2, 1.2], "scale": 20.0}


def _states(surface, rng, m=12):
    """Random centroid states (u, X) on a straight projection through O."""
    c = np.asarray(surface.domain.center, float)
    rim = surface.rim_point(0.7) - c
    pts = c + np.outer(np.linspace(-0.95, 0.95, 5), rim)
    pts[1] += 0.05 * rim[::-1]
    path = projection_path(pts)
    u = rng.uniform(0.05, 0.95, m) * path.length
    p = path.evaluate(u)[0]
    X = np.asarray(surface.lift(p[:, 0], p[:, 1]), float)
    return path, u, X


@pytest.mark.parametrize("spec", PRESETS + ["typed"])
def test_analytic_rhs_equals_the_stencil_rhs(spec):
    surface = resolve_surface(TYPED if spec == "typed" else spec)
    rng = np.random.default_rng(7)
    path, u, X = _states(surface, rng)
    field = SurfaceField(surface, path.length)
    fast, ref = _ScalarRhs(field, path), _ScalarRhs(field, path, analytic=False)
    assert fast.derivatives is not None and ref.derivatives is None
    for ui, xi in zip(u, X, strict=True):
        y = np.array([ui, xi, 0.3, 0.0, 0.0])
        a, b = fast._rhs_analytic(y), ref(0.0, y)
        assert a is not None
        # du/dS and dX/dS agree to rounding; kappa1 to the stencil's ~1e-12 error
        assert a[:2] == pytest.approx(b[:2], rel=1e-12, abs=1e-13)
        assert a[2] == pytest.approx(b[2], rel=1e-8, abs=1e-9 / path.length)


def test_the_analytic_line_equals_the_reference_line():
    sphere = load_preset("hemisphere")
    path = projection_path([[-25.0, 0.0], [-10.0, 4.0], [0.0, 0.0], [10.0, 4.0], [25.0, 0.0]])
    fast = integrate_centroid(sphere, path, 2)
    ref = integrate_centroid(sphere, path, 2, analytic=False)
    assert fast.length == pytest.approx(ref.length, rel=1e-9)
    S = np.linspace(0.0, fast.length, 41)
    assert np.max(np.abs(fast.state(S) - ref.state(S))) < 1e-7 * 25.0


def test_a_great_circle_has_the_length_of_half_its_circle():
    sphere = load_preset("hemisphere")
    path = projection_path([[-25.0, 0.0], [-12.0, 0.0], [0.0, 0.0], [12.0, 0.0], [25.0, 0.0]])
    line = integrate_centroid(sphere, path, 2, rtol=1e-11)
    assert line.length == pytest.approx(math.pi * 25.0, rel=1e-9)
    g = line.geometry(np.linspace(0.0, line.length, 9))
    assert np.allclose(g.kappa2, 1.0 / 25.0, rtol=1e-7)
    assert np.allclose(g.kappa1, 0.0, atol=1e-9)


def _build(design, surface, mirrors: bool, monkeypatch):
    memo = _memo(surface)
    memo.pop("caged_lines", None)
    memo.pop("exact_mirrors", None)
    with monkeypatch.context() as m:
        if not mirrors:
            m.setattr(cb, "_find_exact_mirrors", lambda s: ())
        build = cb.build_caged(design, surface)
        lines = list(memo["caged_lines"].values())
    memo.pop("exact_mirrors", None)
    return build, lines


@pytest.mark.parametrize(("name", "halves"), [("ellipsoid", True), ("caged-24", False)])
def test_mirrored_ribbons_equal_their_own_integration(name, halves, monkeypatch):
    design = load_source(name).design
    surface = resolve_surface(design.surface)
    fast, lines = _build(design, surface, True, monkeypatch)
    ref, ref_lines = _build(design, surface, False, monkeypatch)
    # the reuse really happened (else this test compares a path with itself)
    assert sum(isinstance(ln, MappedLine) for ln in lines) >= 3
    # the ellipsoid's ribbons along its axes are their own reversed mirror images
    assert any(getattr(ln, "symmetric", False) for ln in lines) == halves
    assert not any(isinstance(ln, MappedLine) for ln in ref_lines)
    size = float(np.max(np.abs(surface.domain.boundary)))
    for a, b in zip(fast.ribbons, ref.ribbons, strict=True):
        assert a.Ls == pytest.approx(b.Ls, rel=1e-8)
        ta, tb = a.target, b.target
        assert np.max(np.abs(ta.points - tb.points)) < 1e-6 * size
        for k in ("e1", "e2", "e3"):
            assert np.max(np.abs(getattr(ta, k) - getattr(tb, k))) < 1e-6
        assert np.max(np.abs(ta.kappa1 - tb.kappa1)) < 1e-6 / size
        assert np.max(np.abs(ta.width - tb.width)) < 1e-6 * size
        assert np.max(np.abs(a.precursor.points - b.precursor.points)) < 1e-6 * size
        for ea, eb in zip(a.ends, b.ends, strict=True):
            assert np.max(np.abs(ea.precursor_point - eb.precursor_point)) < 1e-6 * size
            assert np.max(np.abs(ea.rotation - eb.rotation)) < 1e-6
    assert fast.beta == pytest.approx(ref.beta, abs=1e-8)


def _ellipsoid(extra: str = ""):
    return resolve_surface({"kind": "implicit", "F": f"x^2/4 + y^2/9 + z^2/25{extra} - 1",
                            "side": "x > 0", "scale": 5.0})


def test_a_mirror_the_surface_keeps_only_to_1e_9_is_not_reused():
    # the detection (1e-7) sees both mirrors on all three; the reuse only exact ones
    assert cb._exact_mirrors(_ellipsoid()) == ((-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))
    assert cb._exact_mirrors(_ellipsoid(" + 1e-9*y")) == ((1.0, -1.0),)
    # y z keeps the rotation by pi (both mirrors at once), breaks each mirror
    assert cb._exact_mirrors(_ellipsoid(" + 1e-9*y*z")) == ((-1.0, -1.0),)


@pytest.mark.parametrize("spec", PRESETS + ["typed"])
def test_scalar_evaluation_equals_numpy(spec):
    surface = resolve_surface(TYPED if spec == "typed" else spec)
    rng = np.random.default_rng(3)
    c = np.asarray(surface.domain.center, float)
    yz = c + 0.6 * (surface.rim_points(rng.uniform(0, 2 * np.pi, 20)) - c) * rng.uniform(
        0.1, 1.0, (20, 1))
    x = np.asarray(surface.lift(yz[:, 0], yz[:, 1]), float)
    P = np.column_stack([x, yz])
    derivatives = surface.scalar_derivatives()
    g_np, H_np = surface.grad(P), surface.hessian(P)
    for k, p in enumerate(P):
        g, h = derivatives(*p.tolist())
        assert np.allclose(g, g_np[k], rtol=1e-13, atol=1e-15 * np.max(np.abs(g_np[k])))
        H = H_np[k][[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]
        assert np.allclose(h, H, rtol=1e-12, atol=1e-13 * np.max(np.abs(H_np[k])))


@pytest.mark.parametrize("text", ["sqrt(y - 2)", "log(y - 1)", "1/(y - 1)", "exp(1000*y)",
                                  "(y - 2)^0.5", "arcsin(2*y)"])
def test_scalar_evaluation_refuses_where_numpy_gives_nan_or_inf(text):
    expr = compile_expression(text, ("y",))
    with pytest.raises(ScalarDomain):
        expr.scalar((1.0,))
    assert not np.isfinite(expr(y=1.0))


def test_scalar_sign_keeps_nan_as_numpy():
    d = compile_expression("abs(y)", ("y",)).diff("y")
    assert d.scalar((-2.0,)) == -1.0 and d.scalar((0.0,)) == 0.0
    assert math.isnan(d.scalar((math.nan,))) and math.isnan(float(d(y=math.nan)))


def _arrays(build):
    out = []
    for r in build.ribbons:
        t, p = r.target, r.precursor
        out += [t.points, t.e1, t.e3, t.kappa1, t.theta, t.width, p.points, p.E3,
                p.outline_left, *(e.precursor_point for e in r.ends),
                *(e.rotation for e in r.ends)]
    return out


def test_a_drag_build_equals_a_cold_build_of_the_same_design():
    # the per-surface memos (lines, layouts, targets, rim points) of the
    # designs before must not change the next design's build
    design = load_source("ellipsoid").design
    warm = resolve_surface(design.surface)
    from studio.design.strategy import strategy_of

    strategy = strategy_of(design)
    b1 = {h.name: h for h in strategy.handles(design, warm)}["R2.B1"].position
    strategy.build(design, warm)
    moved = design
    for k in (1, 2, 3):
        moved = strategy.move_handle(design, warm, "R2.B1", (b1[0] + 0.05 * k, b1[1]))
        drag = strategy.build(moved, warm)
    cold = strategy.build(moved, resolve_surface(design.surface))
    assert drag.beta == cold.beta
    for a, b in zip(_arrays(drag), _arrays(cold), strict=True):
        assert np.array_equal(a, b)
    # each build owns its arrays: changing one leaves the memo and the next build alone
    drag.ribbons[0].target.points[:] = 0.0
    again = strategy.build(moved, warm)
    assert np.array_equal(again.ribbons[0].target.points, cold.ribbons[0].target.points)


def test_memoised_rim_points_equal_the_surface_s_own():
    from studio.design.surfaces import rim_points

    surface = resolve_surface("caged-24")
    angles = np.linspace(-3.0, 3.0, 37)
    first = rim_points(surface, angles[::2])
    both = rim_points(surface, angles)  # half of them from the memo
    assert np.array_equal(both[::2], first)
    assert np.array_equal(both, surface.rim_points(angles))


@pytest.mark.parametrize("spec", PRESETS + ["ellipsoid-printed", "arch", "typed"])
def test_liftable_is_where_the_lift_is_finite(spec):
    surface = resolve_surface(TYPED if spec == "typed" else spec)
    rng = np.random.default_rng(11)
    b, c = surface.domain.boundary, surface.domain.center
    k = rng.integers(0, len(b), 2000)
    p = np.vstack([c + rng.uniform(0.0, 1.3, (2000, 1)) * (b[k] - c), b, c[None]])
    lift = np.isfinite(surface.lift(p[:, 0], p[:, 1]))
    assert 0 < lift.sum() < len(p)  # both kinds of points are tried
    assert np.array_equal(surface.liftable(p[:, 0], p[:, 1]), lift)


def test_bench_build_times_every_case_and_refuses_a_bad_baseline(tmp_path, capsys):
    import argparse
    import json

    from studio.cli import UserError, bench_build

    args = argparse.Namespace(repeat=1, json=str(tmp_path / "b.json"), baseline=None)
    assert bench_build.run(args) == 0
    out = json.loads((tmp_path / "b.json").read_text())
    assert set(out["cases"]) == {*bench_build.CENTRAL, bench_build.FRAMEWORK, bench_build.DRAG}
    assert all(c["median_cpu_ms"] > 0 for c in out["cases"].values())
    assert "ellipsoid_framework" in capsys.readouterr().out
    with pytest.raises(UserError, match="holds no studio/design/ribbons.py"):
        bench_build.run_build(argparse.Namespace(repeat=1, json=None, baseline=str(tmp_path)))
    with pytest.raises(UserError, match="--repeat"):
        bench_build.run_build(argparse.Namespace(repeat=0, json=None, baseline=None))


@pytest.mark.parametrize("name", ["ellipsoid", "caged-24"])
def test_memoised_orbits_equal_a_fresh_match_and_follow_the_symmetry(name):
    import dataclasses

    from studio.design.caged import _orbits, mirrors_of, orbits
    from studio.design.document import load_source
    from studio.design.surfaces import resolve_surface

    design = load_source(name).design
    surface = resolve_surface(name)
    first = orbits(design, surface)
    assert orbits(design, surface) is first  # the memo answers the second time
    assert first == _orbits(design, surface, mirrors_of(design, surface))
    plain = dataclasses.replace(design, symmetry=())
    assert orbits(plain, surface) == _orbits(plain, surface, ())
    assert len(orbits(plain, surface)[0]) > len(first[0])  # no mirrors: more orbits


def test_the_kept_layout_check_answers_for_the_design_asked_not_the_last():
    import dataclasses

    from studio.design.caged import cuts_of
    from studio.design.caged_build import _check_layout, check_layout
    from studio.design.document import load_source
    from studio.design.surfaces import resolve_surface

    design = load_source("ellipsoid").design
    surface = resolve_surface("ellipsoid")
    cuts = cuts_of(design, surface)
    crossed = cuts.copy()
    crossed[1, 0, 1], crossed[0, 1, 1] = cuts[0, 1, 1], cuts[1, 0, 1]  # two B's swapped
    bad = dataclasses.replace(design, cuts=crossed)
    for d in (design, bad, design, bad, dataclasses.replace(design, central_fraction=0.08)):
        got = check_layout(d, surface)
        fresh = _check_layout(d, surface, cuts_of(d, surface))
        assert got[0] == fresh[0]
        assert [lay.index for lay in got[1]] == [lay.index for lay in fresh[1]]
    assert check_layout(bad, surface)[0] and not check_layout(design, surface)[0]
    problems = check_layout(bad, surface)[0]
    problems.append("changed by the caller")
    assert "changed by the caller" not in check_layout(bad, surface)[0]
