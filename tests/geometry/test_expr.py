"""The safe expression compiler: refusals, values, derivatives."""

import pickle

import numpy as np
import pytest

from studio.geometry.expr import MAX_LENGTH, ExpressionError, compile_expression
from studio.geometry.surface import SurfaceError

XYZ = ("x", "y", "z")

# (text, column, token, words the message must contain)
HOSTILE = [
    ("__import__('os').system('x')", 1, "__import__", "unknown name '__import__'"),
    ("().__class__", 1, "(", "tuple"),
    ("x.real", 2, ".real", "attribute access '.real'"),
    ("open('f')", 1, "open", "unknown name 'open'"),
    ("lambda: 1", 1, "lambda", "lambda"),
    ("[x for x in y]", 1, "[", "comprehension"),
    ("x[0]", 2, "[", "subscript"),
    ("'a'", 1, "'a'", "string 'a'"),
    ("f'{x}'", 1, "f", "f-string"),
    ("1 if x else 2", 3, "if", "conditional expression"),
    ("x < 1", 3, "<", "comparison '<'"),
    ("x and y", 3, "and", "boolean operator 'and'"),
    ("(x := 1)", 4, ":=", "assignment ':='"),
    ("sin(x, y)", 1, "sin", "sin() takes 1 argument, got 2"),
    ("sin(x=1)", 5, "x=", "keyword argument 'x='"),
    ("globals()", 1, "globals", "unknown name 'globals'"),
    ("eval('1')", 1, "eval", "unknown name 'eval'"),
    ("x.__class__.__mro__", 2, ".__class__", "attribute access '.__class__'"),
    ("np.sin(x)", 3, ".sin", "attribute access '.sin'"),
    ("sin.__call__(x)", 4, ".__call__", "attribute access '.__call__'"),
    ("*x", 1, "*", "invalid syntax"),
    ("b'x'", 1, "b'x'", "bytes b'x'"),
    ("x + w", 5, "w", "unknown name 'w'"),
    ("x % 2", 3, "%", "operator '%'"),
    ("x // 2", 3, "//", "operator '//'"),
    ("not x", 1, "not", "operator 'not'"),
    ("~x", 1, "~", "operator '~'"),
    ("x(2)", 1, "x", "'x' is not a function"),
    ("sin + 1", 1, "sin", "function 'sin' must be called"),
    ("True", 1, "True", "'True' is not allowed"),
    ("1j * x", 1, "1j", "complex number '1j'"),
    ("{1: x}", 1, "{", "dict"),
    ("[x, y]", 1, "[", "list"),
    ("x, y", 1, "x", "tuple"),
    ("1e999 * x", 1, "1e999", "too large"),
    ("(yield)", 2, "yield", "'yield'"),
    ("x = 1", 3, "=", "invalid syntax"),
    ("x +", 4, "", "at the end of the expression"),
    ("sin(x", 4, "(", "was never closed"),
    ("x )", 3, ")", "unmatched ')'"),
    ("sqrt(x) @ y", 9, "@", "operator '@'"),
    ("x ** y ^ 2 if 1 else 3", 12, "if", "conditional expression"),
    ("x ＋ 1", 3, "＋", "unexpected character"),
    ("x\x00", 2, "\x00", "unexpected character"),
    ("getattr(x, 'real')", 1, "getattr", "unknown name 'getattr'"),
    ("sin(*x)", 5, "*", "starred"),
    ("arctan2(x)", 1, "arctan2", "arctan2() takes 2 arguments, got 1"),
]


@pytest.mark.parametrize("text, column, token, words", HOSTILE)
def test_hostile_input_is_refused_with_column_and_token(text, column, token, words):
    with pytest.raises(ExpressionError) as info:
        compile_expression(text, XYZ)
    err = info.value
    assert words in err.message, err.message
    assert err.column == column, str(err)
    assert err.token == token, str(err)
    assert str(err) == f"{err.message} at column {column}"


def test_enough_hostile_cases():
    assert len(HOSTILE) >= 25


def test_example_message_of_the_brief():
    with pytest.raises(ExpressionError, match=r"^unknown name 'open' at column 1$"):
        compile_expression("open('f')", XYZ)


def test_too_long():
    text = "+".join(["x"] * 1001)
    assert len(text) > MAX_LENGTH
    with pytest.raises(ExpressionError, match="too long") as info:
        compile_expression(text, XYZ)
    assert info.value.column == MAX_LENGTH + 1


def test_deep_parentheses():
    text = "(" * 500 + "x" + ")" * 500
    with pytest.raises(ExpressionError, match="nested deeper than 50") as info:
        compile_expression(text, XYZ)
    assert info.value.column == 51 and info.value.token == "("


def test_deep_operators():
    with pytest.raises(ExpressionError, match="nested too deeply"):
        compile_expression("-" * 1999 + "x", XYZ)
    with pytest.raises(ExpressionError, match="nested too deeply"):
        compile_expression("**".join(["x"] * 60), XYZ)


def test_long_flat_sums_and_products_are_fine():
    n = 600
    e = compile_expression("+".join(["x"] * n), ("x",))
    assert e(x=np.array([1.5])) == pytest.approx(1.5 * n)
    e = compile_expression("*".join(["x"] * 300), ("x",))
    assert e(x=np.array([1.001])) == pytest.approx(1.001**300)
    assert e.diff("x")(x=1.0) == pytest.approx(300.0)


def test_errors_are_surface_errors_and_picklable():
    with pytest.raises(SurfaceError):
        compile_expression("open('x')", XYZ)
    err = ExpressionError("unknown name 'q'", 3, "q")
    back = pickle.loads(pickle.dumps(err))
    assert (back.message, back.column, back.token) == ("unknown name 'q'", 3, "q")
    assert str(back) == "unknown name 'q' at column 3"


def test_columns_count_the_users_characters():
    # '^' becomes '**' and 'π' becomes 'pi' internally; columns stay the user's
    with pytest.raises(ExpressionError) as info:
        compile_expression("x^2 + π*q", XYZ)
    assert (info.value.column, info.value.token) == (9, "q")
    with pytest.raises(ExpressionError) as info:
        compile_expression("  x + bad", XYZ)
    assert (info.value.column, info.value.token) == (7, "bad")


def test_empty_and_non_text():
    with pytest.raises(ExpressionError, match="empty"):
        compile_expression("   ", XYZ)
    with pytest.raises(ExpressionError, match="must be text"):
        compile_expression(3, XYZ)


# --- values --------------------------------------------------------------------

rng = np.random.default_rng(7)
X = rng.uniform(-0.9, 0.9, 200)
Y = rng.uniform(-0.9, 0.9, 200)
Z = rng.uniform(0.1, 2.0, 200)

VALUES = [
    ("x^2 + y^2 + z^2 - 25^2", lambda x, y, z: x**2 + y**2 + z**2 - 25**2),
    (
        "2*x - cos(pi*sqrt(y^2 + z^2)) - 1",
        lambda x, y, z: 2 * x - np.cos(np.pi * np.sqrt(y**2 + z**2)) - 1,
    ),
    ("-x^2", lambda x, y, z: -(x**2)),
    ("2^-1 * x", lambda x, y, z: 2**-1 * x),
    ("x - y - z", lambda x, y, z: x - y - z),
    ("x / y / z", lambda x, y, z: x / y / z),
    ("x / y * z", lambda x, y, z: x / y * z),
    ("+x - -y", lambda x, y, z: +x - -y),
    ("x**y**2 + 1", lambda x, y, z: np.abs(x) ** y**2 + 1 if False else x ** (y**2) + 1),
    ("e^x + pi", lambda x, y, z: np.e**x + np.pi),
    (
        "asin(x) + acos(y) + atan(z) + atan2(x, z)",
        lambda x, y, z: np.arcsin(x) + np.arccos(y) + np.arctan(z) + np.arctan2(x, z),
    ),
    (
        "sinh(x)*cosh(y)/tanh(z) + log(z) + exp(-x) + abs(y) + tan(x)",
        lambda x, y, z: (
            np.sinh(x) * np.cosh(y) / np.tanh(z) + np.log(z) + np.exp(-x) + np.abs(y) + np.tan(x)
        ),
    ),
    (
        "3/4*((z - 1.5)^3/9 - (z - 1.5))^2",
        lambda x, y, z: 3 / 4 * ((z - 1.5) ** 3 / 9 - (z - 1.5)) ** 2,
    ),
    ("x · y × z − 1", lambda x, y, z: x * y * z - 1),
]


@pytest.mark.parametrize("text, ref", VALUES)
def test_values_match_numpy(text, ref):
    e = compile_expression(text, XYZ)
    with np.errstate(all="ignore"):
        want = ref(X, Y, Z)
    np.testing.assert_allclose(e(x=X, y=Y, z=Z), want, rtol=1e-14, atol=0)
    assert e.text == text


def test_broadcasting_and_constants():
    e = compile_expression("x + y", XYZ)
    assert e(x=np.zeros((3, 1)), y=np.arange(4.0)).shape == (3, 4)
    c = compile_expression("2*pi", XYZ)
    assert c.is_constant
    assert c(x=np.zeros(5)).shape == (5,)
    assert float(c()) == pytest.approx(2 * np.pi)
    assert compile_expression("x + 1", XYZ).names == {"x"}


def test_call_checks_names():
    e = compile_expression("x + y", XYZ)
    with pytest.raises(TypeError, match="missing"):
        e(x=1.0)
    with pytest.raises(TypeError, match="unknown"):
        e(x=1.0, y=1.0, w=2.0)


def test_greek_letters():
    e = compile_expression("cos(α)*sin(β)", ("alpha", "beta"))
    assert e(alpha=0.3, beta=0.4) == pytest.approx(np.cos(0.3) * np.sin(0.4))


def test_invalid_values_give_nan_without_warnings():
    e = compile_expression("sqrt(x) + log(x) + 1/x", ("x",))
    with np.errstate(all="raise"):
        out = e(x=np.array([-1.0, 0.0]))
    assert np.isnan(out[0])


def test_expressions_pickle():
    e = compile_expression("sin(x)*y", XYZ)
    d = e.diff("x")
    for obj in (e, d):
        back = pickle.loads(pickle.dumps(obj))
        assert back(x=0.3, y=2.0, z=0.0) == obj(x=0.3, y=2.0, z=0.0)


# --- derivatives ------------------------------------------------------------------

DERIVATIVES = [
    "x^2 + y^2 + z^2 - 25^2",
    "2*x - cos(pi*sqrt(y^2 + z^2)) - 1",
    "9*x + (y^2 + z^2)^2 - 9",
    "x^2 + y^2 - 3/4*((z - 1.5)^3/9 - (z - 1.5))^2",
    "x^2 - (sqrt(1 - y^2) + 0.5)^2 + z^2",
    "sin(x)*cos(y)*tan(z)",
    "exp(x*y)/log(z + 2) - abs(x - 0.05)",
    "arcsin(x/2) + arccos(y/2) + arctan(z)",
    "arctan2(x, z) + atan2(y - 1, x + 2)",
    "sinh(x)*cosh(y) - tanh(x*z)",
    "x^y + z^(x + 1) + 2^x",
    "x/y/z - 1/(x*x + 1)",
    "sqrt(x^2 + 1)^3 - (x*y*z)^0.5",
]


def _fd(f, point, var, h):
    p1, p2 = dict(point), dict(point)
    p1[var] = point[var] + h
    p2[var] = point[var] - h
    return (f(**p1) - f(**p2)) / (2 * h)


@pytest.mark.parametrize("text", DERIVATIVES)
def test_derivatives_match_central_differences(text):
    e = compile_expression(text, XYZ)
    rng = np.random.default_rng(abs(hash(text)) % 2**32)
    pts = {
        "x": rng.uniform(0.2, 0.9, 30),
        "y": rng.uniform(0.2, 0.9, 30),
        "z": rng.uniform(0.2, 0.9, 30),
    }
    for var in XYZ:
        d = e.diff(var)
        h = 1e-5
        fd = _fd(e, pts, var, h)
        exact = d(**pts)
        scale = np.maximum(np.abs(exact), 1e-3 * np.max(np.abs(exact)) + 1e-12)
        assert np.max(np.abs(exact - fd) / scale) < 1e-7, (text, var, d.text)
        # second derivatives (the Hessian comes from here)
        for var2 in XYZ:
            dd = d.diff(var2)
            fd2 = _fd(d, pts, var2, h)
            exact2 = dd(**pts)
            scale2 = np.maximum(np.abs(exact2), 1e-3 * np.max(np.abs(exact2)) + 1e-12)
            assert np.max(np.abs(exact2 - fd2) / scale2) < 1e-6, (text, var, var2, dd.text)


def test_every_function_is_covered_by_the_derivative_tests():
    from studio.geometry.expr import ALIASES, FUNCTIONS

    used = " ".join(DERIVATIVES)
    for name in FUNCTIONS:
        assert name + "(" in used or any(a + "(" in used for a, t in ALIASES.items() if t == name)


def test_derivatives_stay_small():
    e = compile_expression("x^2 + y^2 + z^2 - 25^2", XYZ)
    assert e.diff("x").text == "2 * x"
    assert e.diff("x").diff("x").text == "2"
    assert e.diff("x").diff("y").text == "0"
    p = compile_expression("2*x + y^2 + z^2 - 1", XYZ)
    assert p.diff("x").text == "2"
    assert compile_expression("3*x*y", XYZ).diff("z").text == "0"


def test_derivative_text_recompiles():
    e = compile_expression("sin(x)*y^3/z - exp(-x*z)", XYZ)
    for v in XYZ:
        d = e.diff(v)
        again = compile_expression(d.text, XYZ)
        np.testing.assert_allclose(again(x=X, y=Y, z=Z), d(x=X, y=Y, z=Z), rtol=1e-13)


def test_diff_unknown_variable():
    with pytest.raises(ValueError, match="not a variable"):
        compile_expression("x", XYZ).diff("q")
