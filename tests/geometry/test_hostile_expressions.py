"""Hostile surface input: every refusal is one StudioInputError line naming
the field or token and the real reason, and none takes more than seconds."""

import time

import pytest

from studio.geometry import ExpressionError, StudioInputError, surface_from_spec
from studio.geometry.expr import MAX_DERIVATIVE_OPS, compile_expression

SPHERE = "x^2 + y^2 + z^2 - 1"


def _build(spec):
    """Make the surface and ask everything a design asks first."""
    s = surface_from_spec(spec)
    d = s.domain
    s.lift(d.center[:1], d.center[1:])
    return s


def _refusal(spec) -> str:
    with pytest.raises(StudioInputError) as info:
        _build(spec)
    msg = str(info.value)
    assert "\n" not in msg and msg.strip() == msg
    return msg


# -- expressions that are not real or not finite where D starts ---------------------

NOT_FINITE = [
    ("x - 0/0", "not a real number"),
    ("x + sqrt(-1)", "not a real number"),
    (SPHERE + " + log(-1)", "not a real number"),
    (SPHERE + " + 0*9**9**9", "not a real number"),
    (SPHERE + " + arccos(2)", "not a real number"),
    (SPHERE + " + log(0)", "-infinite"),
    ("x^2 + y^2 + z^2 - 10**400", "-infinite"),
    ("x - 1/(y^2+z^2)", "-infinite"),
    (SPHERE + " + exp(1000)", "+infinite"),
    (SPHERE + " + 1/(y*z) - 1/(y*z)", "not a real number"),
]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("F, reason", NOT_FINITE)
def test_non_finite_F_is_named_not_taken_for_outside_the_region(F, reason):
    msg = _refusal({"kind": "implicit", "F": F})
    assert reason in msg
    assert f"F = {F!r}" in msg
    assert "(0, 0, 0)" in msg
    assert "outside the region" not in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("region", ["y^2 + z^2 - 1 + sqrt(-1) <= 0", "log(y^2 + z^2) <= 1"])
def test_non_finite_region_is_named(region):
    msg = _refusal({"kind": "implicit", "F": SPHERE, "region": region})
    assert f"region {region!r}" in msg
    assert "outside the region" not in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("f", ["1 - y^2 - z^2 + 0/0", "log(y^2 + z^2)"])
def test_non_finite_explicit_f_is_named(f):
    msg = _refusal({"kind": "explicit", "f": f, "y_range": [-1, 1], "z_range": [-1, 1]})
    assert f"f = {f!r}" in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("F", [SPHERE + " + 0*x^(9^9^9)", SPHERE + " + 0*sqrt(1.5 - x)"])
def test_F_that_is_not_real_above_D_is_named(F):
    msg = _refusal({"kind": "implicit", "F": F})
    assert "not a real number at (x, y, z) = (2, " in msg and "above D" in msg


def test_a_sqrt_whose_nan_bounds_D_is_still_a_surface():
    # NaN beyond the rim is how sqrt writes a dome: only the centre must be real
    s = _build({"kind": "implicit", "F": "x - sqrt(1 - y^2 - z^2)"})
    assert float(s.lift(0.0, 0.0)) == pytest.approx(1.0)


# -- domains that are unbounded, degenerate or not star-shaped ----------------------


@pytest.mark.timeout(10)
@pytest.mark.parametrize("F", ["x - 1", "x - exp(exp(exp(y^2+z^2)))", "x - 2 - sin(y)"])
def test_unbounded_domain_is_refused(F):
    assert "never leaves D" in _refusal({"kind": "implicit", "F": F})


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "region", ["y^2 + z^2 <= 0", "z^2 <= 0", "y^2 <= 0", "abs(y) + abs(z) <= 0"]
)
def test_degenerate_domain_is_refused(region):
    msg = _refusal({"kind": "implicit", "F": SPHERE, "region": region})
    assert "D has no area" in msg


@pytest.mark.timeout(10)
def test_not_star_shaped_is_refused():
    msg = _refusal({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 100 + 1/(z + 12.5)"})
    assert "not star-shaped" in msg


# -- height and scale ------------------------------------------------------------------


@pytest.mark.timeout(10)
@pytest.mark.parametrize("height", [0, -1, 0.0, "-pi"])
def test_non_positive_height_is_refused(height):
    msg = _refusal({"kind": "implicit", "F": SPHERE, "height": height})
    assert "height must be positive" in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("height", [float("nan"), float("inf"), "1/0", "0/0"])
def test_non_finite_height_is_refused(height):
    assert "height" in _refusal({"kind": "implicit", "F": SPHERE, "height": height})


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "F, height, words",
    [(SPHERE, 0.1, "too low"), (SPHERE, 0.5, "too low"), (SPHERE, 1e300, "must lie in"),
     ("x^2 + y^2 + z^2 - 1e-6", 1e5, "times the radius of D")],
)
def test_height_that_cannot_bracket_the_surface_is_refused(F, height, words):
    msg = _refusal({"kind": "implicit", "F": F, "height": height})
    assert words in msg and "height" in msg


def test_an_adequate_height_is_used():
    s = _build({"kind": "implicit", "F": SPHERE, "height": 3})
    assert float(s.lift(0.0, 0.0)) == pytest.approx(1.0)


@pytest.mark.timeout(10)
@pytest.mark.parametrize("scale", [1e308, 1e-308, 1e7, 0, -1, float("nan")])
def test_scale_out_of_range_is_refused(scale):
    assert "scale" in _refusal({"kind": "implicit", "F": SPHERE, "scale": scale})


HUGE_INT = 10**400
BAD_SPECS = [
    ({"kind": "implicit", "F": SPHERE, "scale": HUGE_INT}, "scale must be a finite number"),
    ({"kind": "implicit", "F": SPHERE, "center": [HUGE_INT, 0]}, "center[0] must be a finite"),
    ({"kind": "implicit", "F": SPHERE, "center": [1e308, 0]}, "center[0] must lie in"),
    ({"kind": "implicit", "F": SPHERE, "extent": 1e308}, "extent must lie in"),
    ({"kind": "implicit", "F": SPHERE, "extent": 1e-308}, "extent must be at least"),
    ({"kind": "implicit", "F": SPHERE, "side": "x > 1e308"}, "side condition"),
    ({"kind": "implicit", "F": SPHERE, "region": ["y <= 1"] * 1000}, "at most 16 inequalities"),
    ({"kind": "implicit", "F": SPHERE, "name": "n" * 100_000}, "name must be at most 80"),
    ({"kind": "implicit", "F": SPHERE, "name": "two\nlines"}, "name must be at most 80"),
    ({"kind": "k" * 10_000, "F": SPHERE}, "unknown surface kind"),
    ({"kind": "explicit", "f": "1 - y^2 - z^2", "y_range": [-1, 1], "z_range": [-1, 1],
      "clip_to_platform": "false"}, "clip_to_platform must be true or false"),
    (dict({"kind": "implicit", "F": SPHERE}, **{f"key{i}" * 40: 1 for i in range(1000)}),
     "(1000 in all)"),
    ({"kind": "explicit", "f": "1 - y^2 - z^2", "y_range": [-1e308, 1e308], "z_range": [-1, 1]},
     "y_range[0] must lie in"),
    ({"kind": "explicit", "f": "1 - y^2 - z^2", "y_range": [-HUGE_INT, 1], "z_range": [-1, 1]},
     "y_range[0] must be a finite"),
    ({"kind": "revolution", "control_points": [[0, HUGE_INT], [1, 1], [2, 0]]}, "control points"),
    ({"kind": "revolution", "control_points": [[0, 1e300], [1, 1], [2, 0]]}, "control points"),
    ({"kind": "revolution", "control_points": [[i, 1.0] for i in range(100_000)] + [[1e5, 0]]},
     "at most 1000"),
    ({"kind": "parametric", "x": "1 - alpha^2", "y": "alpha*cos(beta)", "z": "alpha*sin(beta)",
      "alpha_range": [0, 1e308], "beta_range": [0, "2*pi"]}, "alpha_range[1] must lie in"),
    ({"kind": "parametric", "x": "1 - alpha^2", "y": "1e300*alpha*cos(beta)",
      "z": "alpha*sin(beta)", "alpha_range": [0, 1], "beta_range": [0, "2*pi"]},
     "reaches a coordinate of 1e+300"),
    ({"kind": "implicit", "F": "x^2 + 1e-20*(y^2 + z^2) - 1"}, "D reaches 1e+10 equation units"),
]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("spec, words", BAD_SPECS)
def test_numbers_and_lists_of_a_spec_are_bounded(spec, words):
    msg = _refusal(spec)
    assert words in msg and len(msg) < 300, msg


# -- work: derivatives are bounded, equal factors merge -------------------------------


@pytest.mark.timeout(10)
@pytest.mark.parametrize("n", [50, 200, 900])
def test_products_of_equal_factors_become_powers(n):
    text = "x - 0.5 + " + "*".join(["y"] * n) + " * 1e-9"
    e = compile_expression(text)
    hess = [e.diff(a).diff(b) for a in "xyz" for b in "xyz"]
    assert max(h.operations for h in hess) < 20
    yy = hess[4](x=0.0, y=0.5, z=0.0)
    assert yy == pytest.approx(1e-9 * n * (n - 1) * 0.5 ** (n - 2))


def _sums(n, var="y"):
    return "*".join(f"({var}+{i})" for i in range(1, n + 1))


COMPLEX = [
    ({"kind": "implicit", "F": SPHERE + " + 1e-9*" + _sums(40)}, "F: "),
    ({"kind": "implicit", "F": "x - " + _sums(120)}, "F: "),
    ({"kind": "implicit", "F": "x*" + "*".join(f"(x+y+{i})" for i in range(200))}, "F: "),
    ({"kind": "implicit", "F": SPHERE + " + " + "*".join(f"sin(y+{i})" for i in range(60))}, "F: "),
    (
        {"kind": "explicit", "f": "1 - y^2 - z^2 + " + _sums(150, "z"), "y_range": [-1, 1],
         "z_range": [-1, 1]},
        "f: ",
    ),
    (
        {"kind": "parametric", "x": "alpha*" + _sums(120, "beta"), "y": "alpha", "z": "beta",
         "alpha_range": [0, 1], "beta_range": [0, 1]},
        "x: ",
    ),
]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("spec, field", COMPLEX)
def test_expressions_whose_derivatives_are_too_complex_are_refused_quickly(spec, field):
    t0 = time.perf_counter()
    with pytest.raises(ExpressionError) as info:
        surface_from_spec(spec)
    msg = str(info.value)
    assert msg.startswith(field)
    assert "too complex" in msg and str(MAX_DERIVATIVE_OPS) in msg
    assert all(len(v) <= 2000 for v in spec.values() if isinstance(v, str))
    # no timing assertion: the timeout marker is the bound; keep the value for -s runs
    print(f"refused in {time.perf_counter() - t0:.3f} s")


def test_the_budget_is_per_differentiation_and_released():
    # a refused expression leaves no budget behind for the next one
    with pytest.raises(ExpressionError):
        compile_expression("x - " + _sums(120)).diff("y")
    e = compile_expression("x*y*z + sin(x)")
    assert e.diff("x")(x=0.0, y=2.0, z=3.0) == pytest.approx(7.0)


def test_an_expression_error_keeps_its_field_and_column():
    with pytest.raises(ExpressionError) as info:
        surface_from_spec({"kind": "implicit", "F": SPHERE, "region": "y^2 + open(z) <= 1"})
    err = info.value
    assert err.field == "region" and err.column == 7
    assert str(err) == "region: unknown name 'open' at column 7"


def test_evaluation_budgets_nest_and_are_released():
    from studio.geometry.expr import EvaluationLimit, evaluation_budget

    e = compile_expression("x + y")
    with evaluation_budget(5):
        for _ in range(3):
            e(x=1.0, y=2.0)
        with pytest.raises(EvaluationLimit):
            with evaluation_budget(100):  # an inner budget cannot exceed the outer one
                for _ in range(3):
                    e(x=1.0, y=2.0)
    for _ in range(10):  # no budget left behind
        e(x=1.0, y=2.0)
