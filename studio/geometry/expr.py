"""The safe expression compiler for user-typed surface equations.

``compile_expression("x^2 + y^2 + z^2 - 25^2", ("x", "y", "z"))`` parses the
text with Python's :mod:`ast`, checks every node against a whitelist and turns
the tree into small node objects that call numpy. The user text is never
handed to Python's evaluator; it is only parsed, and the resulting tree is
walked by our own code.

Accepted: numbers, the named variables, ``+ - * / **`` (``^`` is read as
``**``, with the usual mathematical precedence), unary minus/plus,
parentheses, the constants ``pi`` and ``e``, and calls of

    sin cos tan sqrt exp log abs arcsin arccos arctan arctan2 sinh cosh tanh

(``asin acos atan atan2`` are aliases). The Greek letters ``α β π`` and the
signs ``· × −`` are accepted as ``alpha beta pi * * -``. Everything else is
refused with :class:`ExpressionError`, whose text names the offending token
and its 1-based column in the original text, e.g.
``unknown name 'open' at column 1``.

:meth:`Expression.diff` differentiates the tree symbolically (chain rule for
every whitelisted function); trivial sums and products are simplified so that
gradients and Hessians stay small. Derivative trees may contain the internal
function ``sign`` (from ``abs``), which users cannot call.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import math
import threading

import numpy as np

from studio.geometry.errors import shown
from studio.geometry.surface import SurfaceError

MAX_LENGTH = 2000  #: characters
#: largest magnitude of a number of a surface spec (ranges, centre, side,
#: extent, height), equation units: with scale <= 1e6 the mm coordinates
#: stay far from overflow in squares and products
MAX_NUMBER = 1e6
MAX_DEPTH = 50  #: nested parentheses, and nested operations after flattening + - and * / chains
#: operations (tree nodes) one evaluation of a derivative may take: the Hessian
#: is evaluated at every step of the centroid integration, so its cost bounds
#: the design time (the presets need at most ~310 for all nine entries)
MAX_DERIVATIVE_OPS = 5000
#: nodes one differentiation may build (work and memory, ~100 bytes a node)
MAX_DIFF_WORK = 50_000

CONSTANTS = {"pi": math.pi, "e": math.e}

#: user-callable functions: name -> (numpy function, number of arguments)
FUNCTIONS: dict[str, tuple[object, int]] = {
    "sin": (np.sin, 1),
    "cos": (np.cos, 1),
    "tan": (np.tan, 1),
    "sqrt": (np.sqrt, 1),
    "exp": (np.exp, 1),
    "log": (np.log, 1),
    "abs": (np.abs, 1),
    "arcsin": (np.arcsin, 1),
    "arccos": (np.arccos, 1),
    "arctan": (np.arctan, 1),
    "arctan2": (np.arctan2, 2),
    "sinh": (np.sinh, 1),
    "cosh": (np.cosh, 1),
    "tanh": (np.tanh, 1),
}
ALIASES = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "arctan2"}
_INTERNAL = {"sign": (np.sign, 1)}  # appears in derivatives only

_CHAR_MAP = {
    "^": "**",
    "\u03b1": "alpha",  # α
    "\u03b2": "beta",  # β
    "\u03c0": "pi",  # π
    "\u00b7": "*",  # ·
    "\u00d7": "*",  # ×
    "\u2212": "-",  # − (minus sign)
    "\t": " ",
    "\n": " ",
    "\r": " ",
}


class ExpressionError(SurfaceError):
    """A refused or malformed expression.

    ``message`` names the offending token, ``column`` is 1-based in the text
    the user typed (None when the whole text is at fault), ``token`` is the
    offending piece of that text, ``field`` the spec key the text came from
    ("F", "region"...; None when not known), which prefixes ``str(err)``.
    """

    def __init__(
        self,
        message: str,
        column: int | None = None,
        token: str | None = None,
        field: str | None = None,
    ):
        super().__init__(message)
        self.message = message
        self.column = column
        self.token = token
        self.field = field

    def __str__(self) -> str:
        where = f"{self.field}: " if self.field else ""
        if self.column is None:
            return where + self.message
        return f"{where}{self.message} at column {self.column}"

    def in_field(self, field: str) -> ExpressionError:
        """The same refusal, said of the spec key ``field`` (kept if already set)."""
        return type(self)(self.message, self.column, self.token, self.field or field)

    def __reduce__(self):
        return (type(self), (self.message, self.column, self.token, self.field))


# ---------------------------------------------------------------------------
# the evaluation tree


class _TooComplex(Exception):
    """Internal: a differentiation ran past its budget of nodes."""


# per thread, because the GUI may compile on a worker while the main thread draws
_BUDGET = threading.local()


def _spend(nodes: int) -> None:
    left = getattr(_BUDGET, "left", None)
    if left is not None:
        left -= nodes
        _BUDGET.left = left
        if left < 0:
            raise _TooComplex


class EvaluationLimit(Exception):
    """An ``evaluation_budget`` ran out; the caller turns it into its own refusal."""


# evaluations left in the innermost evaluation_budget of this thread (None: no budget)
_EVALS = threading.local()


@contextlib.contextmanager
def evaluation_budget(calls: int):
    """Allow at most ``calls`` expression evaluations in the block, then raise
    EvaluationLimit: a bound on work that is the same on every machine (a
    wall-clock limit is not), for loops whose cost depends on the surface."""
    outer = getattr(_EVALS, "left", None)
    start = calls if outer is None else min(calls, outer)
    _EVALS.left = start
    try:
        yield
    finally:
        used = start - _EVALS.left
        _EVALS.left = None if outer is None else outer - used


class Node:
    """A node of a validated expression tree; ``size`` counts the operations
    of one evaluation (the tree's nodes, shared subtrees counted each time)."""

    __slots__ = ("free", "size")
    prec = 9  # printing precedence

    def ev(self, env):  # pragma: no cover - abstract
        raise NotImplementedError

    def d(self, var: str) -> Node:  # pragma: no cover - abstract
        raise NotImplementedError

    def show(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def depth(self) -> int:
        return 1 + max((c.depth() for c in self.children()), default=0)

    def children(self):
        return ()


class Const(Node):
    __slots__ = ("value",)

    def __init__(self, value: float):
        self.value = np.float64(value)
        self.free = frozenset()
        self.size = 1

    def ev(self, env):  # noqa: ARG002 - a constant of every Node
        return self.value

    def d(self, var):  # noqa: ARG002 - a constant of every Node
        return ZERO

    def show(self):
        v = float(self.value)
        if math.isnan(v):
            return "(0/0)"
        if math.isinf(v):
            return "(1/0)" if v > 0 else "(-1/0)"
        text = str(int(v)) if v.is_integer() and abs(v) < 1e16 else repr(v)
        return f"({text})" if v < 0 else text


ZERO = Const(0.0)
ONE = Const(1.0)


def _is_const(node, value=None) -> bool:
    return isinstance(node, Const) and (value is None or node.value == value)


class Var(Node):
    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name
        self.free = frozenset((name,))
        self.size = 1

    def ev(self, env):
        return env[self.name]

    def d(self, var):
        return ONE if var == self.name else ZERO

    def show(self):
        return self.name


class Neg(Node):
    __slots__ = ("arg",)
    prec = 3

    def __init__(self, arg: Node):
        self.arg = arg
        self.free = arg.free
        self.size = 1 + arg.size
        _spend(1)

    def children(self):
        return (self.arg,)

    def ev(self, env):
        return -self.arg.ev(env)

    def d(self, var):
        return neg(self.arg.d(var)) if var in self.free else ZERO

    def show(self):
        return "-" + _wrap(self.arg, 3)


class Sum(Node):
    """``t0 op1 t1 op2 t2 ...`` evaluated left to right, ops '+' or '-';
    a '-' on the first term negates it."""

    __slots__ = ("items",)
    prec = 1

    def __init__(self, items):
        self.items = tuple(items)
        self.free = frozenset().union(*(t.free for _, t in self.items))
        self.size = 1 + sum(t.size for _, t in self.items)
        _spend(1 + len(self.items))

    def children(self):
        return tuple(t for _, t in self.items)

    def depth(self):
        return 1 + max(t.depth() for _, t in self.items)

    def ev(self, env):
        (op, t), *rest = self.items
        acc = t.ev(env)
        if op == "-":
            acc = -acc
        for op, t in rest:
            acc = acc + t.ev(env) if op == "+" else acc - t.ev(env)
        return acc

    def d(self, var):
        if var not in self.free:
            return ZERO
        return sum_items([(op, t.d(var)) for op, t in self.items])

    def show(self):
        out = []
        for i, (op, t) in enumerate(self.items):
            body = _wrap(t, 2 if op == "-" else 1)
            out.append(("-" if op == "-" else "") + body if i == 0 else f" {op} {body}")
        return "".join(out)


class Product(Node):
    """``f0 op1 f1 op2 f2 ...`` evaluated left to right, ops '*' or '/';
    a '/' on the first factor means its reciprocal."""

    __slots__ = ("items",)
    prec = 2

    def __init__(self, items):
        self.items = tuple(items)
        self.free = frozenset().union(*(f.free for _, f in self.items))
        self.size = 1 + sum(f.size for _, f in self.items)
        _spend(1 + len(self.items))

    def children(self):
        return tuple(f for _, f in self.items)

    def ev(self, env):
        (op, f), *rest = self.items
        acc = f.ev(env)
        if op == "/":
            acc = np.float64(1.0) / acc
        for op, f in rest:
            acc = acc * f.ev(env) if op == "*" else acc / f.ev(env)
        return acc

    def d(self, var):
        if var not in self.free:
            return ZERO
        terms = []
        for i, (op, f) in enumerate(self.items):
            df = f.d(var)
            if _is_const(df, 0.0):
                continue
            others = list(self.items[:i]) + list(self.items[i + 1 :])
            if op == "*":
                terms.append(("+", product_items(others + [("*", df)])))
            else:  # d(1/f) = -f'/f^2
                terms.append(("-", product_items(others + [("*", df), ("/", power(f, Const(2)))])))
        return sum_items(terms)

    def show(self):
        out = []
        for i, (op, f) in enumerate(self.items):
            body = _wrap(f, 3 if i else 2)
            if i == 0:
                out.append(body if op == "*" else f"1 / {body}")
            else:
                out.append(f" {op} {body}")
        return "".join(out)


class Pow(Node):
    __slots__ = ("base", "exp")
    prec = 4

    def __init__(self, base: Node, exp: Node):
        self.base, self.exp = base, exp
        self.free = base.free | exp.free
        self.size = 1 + base.size + exp.size
        _spend(1)

    def children(self):
        return (self.base, self.exp)

    def ev(self, env):
        return self.base.ev(env) ** self.exp.ev(env)

    def d(self, var):
        if var not in self.free:
            return ZERO
        a, b = self.base, self.exp
        if var not in b.free:  # b a^(b-1) a'
            lower = (
                Const(b.value - 1.0) if isinstance(b, Const) else sum_items([("+", b), ("-", ONE)])
            )
            return mul(b, power(a, lower), a.d(var))
        if var not in a.free:  # a^b log(a) b'
            log_a = (
                Const(math.log(a.value)) if isinstance(a, Const) and a.value > 0 else func("log", a)
            )
            return mul(self, log_a, b.d(var))
        inner = sum_items(
            [
                ("+", mul(b.d(var), func("log", a))),
                ("+", product_items([("*", b), ("*", a.d(var)), ("/", a)])),
            ]
        )
        return mul(self, inner)

    def show(self):
        base = _wrap(self.base, 5)
        exp = self.exp
        if isinstance(exp, Const) and exp.value >= 0:
            return f"{base}**{exp.show()}"
        return f"{base}**{_wrap(exp, 5)}"


class Func(Node):
    __slots__ = ("name", "args")
    prec = 5

    def __init__(self, name: str, args):
        self.name = name
        self.args = tuple(args)
        self.free = frozenset().union(*(a.free for a in self.args))
        self.size = 1 + sum(a.size for a in self.args)
        _spend(1 + len(self.args))

    def children(self):
        return self.args

    def ev(self, env):
        fn = (FUNCTIONS.get(self.name) or _INTERNAL[self.name])[0]
        return fn(*(a.ev(env) for a in self.args))

    def d(self, var):
        if var not in self.free:
            return ZERO
        name = self.name
        if name == "arctan2":  # atan2(a, b)' = (b a' - a b') / (a^2 + b^2)
            a, b = self.args
            num = sum_items([("+", mul(b, a.d(var))), ("-", mul(a, b.d(var)))])
            den = sum_items([("+", power(a, Const(2))), ("+", power(b, Const(2)))])
            return div(num, den)
        (u,) = self.args
        du = u.d(var)
        if _is_const(du, 0.0):
            return ZERO
        u2 = power(u, Const(2))
        if name == "sin":
            return mul(func("cos", u), du)
        if name == "cos":
            return neg(mul(func("sin", u), du))
        if name == "tan":
            return div(du, power(func("cos", u), Const(2)))
        if name == "sqrt":
            return div(du, mul(Const(2), self))
        if name == "exp":
            return mul(self, du)
        if name == "log":
            return div(du, u)
        if name == "abs":
            return mul(func("sign", u), du)
        if name == "arcsin":
            return div(du, func("sqrt", sum_items([("+", ONE), ("-", u2)])))
        if name == "arccos":
            return neg(div(du, func("sqrt", sum_items([("+", ONE), ("-", u2)]))))
        if name == "arctan":
            return div(du, sum_items([("+", ONE), ("+", u2)]))
        if name == "sinh":
            return mul(func("cosh", u), du)
        if name == "cosh":
            return mul(func("sinh", u), du)
        if name == "tanh":
            return div(du, power(func("cosh", u), Const(2)))
        if name == "sign":
            return ZERO
        raise AssertionError(name)  # pragma: no cover

    def show(self):
        return f"{self.name}({', '.join(a.show() for a in self.args)})"


def _wrap(node: Node, prec: int) -> str:
    text = node.show()
    return f"({text})" if node.prec < prec or (isinstance(node, Const) and node.value < 0) else text


# --- smart constructors used by differentiation (keep derivative trees small)


def _fold(node: Node) -> Node:
    if not node.free and not isinstance(node, Const):
        with np.errstate(all="ignore"):
            return Const(node.ev({}))
    return node


def neg(a: Node) -> Node:
    if isinstance(a, Const):
        return Const(-a.value)
    if isinstance(a, Neg):
        return a.arg
    return Neg(a)


def sum_items(items) -> Node:
    """Sum of (op, term) items, dropping zeros and merging nested sums."""
    flat = []
    for op, t in items:
        if _is_const(t, 0.0):
            continue
        if isinstance(t, Neg):
            op, t = ("-" if op == "+" else "+"), t.arg
        if isinstance(t, Sum):
            for op2, t2 in t.items:
                flat.append((op2 if op == "+" else ("-" if op2 == "+" else "+"), t2))
        else:
            flat.append((op, t))
    if not flat:
        return ZERO
    if len(flat) == 1:
        op, t = flat[0]
        return t if op == "+" else neg(t)
    return _fold(Sum(flat))


def product_items(items) -> Node:
    """Product of (op, factor) items, dropping ones, pulling signs out."""
    flat = []
    negative = False
    for op, f in items:
        if isinstance(f, Neg):
            negative, f = not negative, f.arg
        if isinstance(f, Const) and f.value < 0:
            negative, f = not negative, Const(-f.value)
        if _is_const(f, 1.0):
            continue
        if _is_const(f, 0.0) and op == "*":
            return ZERO
        if isinstance(f, Product):
            for op2, f2 in f.items:
                flat.append((op2 if op == "*" else ("/" if op2 == "*" else "*"), f2))
        else:
            flat.append((op, f))
    consts = [(op, f) for op, f in flat if isinstance(f, Const)]
    if len(consts) > 1:  # fold the numeric factors into one leading constant
        with np.errstate(all="ignore"):
            value = Product(consts).ev({})
        rest = [(op, f) for op, f in flat if not isinstance(f, Const)]
        if value < 0:
            negative, value = not negative, -value
        if value == 0:
            return ZERO
        flat = rest if value == 1 else [("*", Const(value))] + rest
    if not flat:
        node = ONE
    elif len(flat) == 1 and flat[0][0] == "*":
        node = flat[0][1]
    else:
        node = _fold(Product(flat))
    return neg(node) if negative else node


def mul(*factors: Node) -> Node:
    return product_items([("*", f) for f in factors])


def div(a: Node, b: Node) -> Node:
    return product_items([("*", a), ("/", b)])


def power(a: Node, b: Node) -> Node:
    if _is_const(b, 1.0):
        return a
    if _is_const(b, 0.0):
        return ONE
    return _fold(Pow(a, b))


def func(name: str, *args: Node) -> Node:
    return _fold(Func(name, args))


# ---------------------------------------------------------------------------
# the compiled expression


# ---------------------------------------------------------------------------
# scalar evaluation: the tree as nested closures over Python floats
#
# The centroid integrator evaluates a surface's gradient and Hessian at one
# point ~10^3 times per ribbon, where numpy's per-call cost on 1-element
# arrays (and the tree walk through dicts of arrays) is ~100x the arithmetic.
# A closure per node calls the math module directly. math raises where numpy
# returns inf or NaN (sqrt(-1), log(0), 1/0, an overflow): the caller catches
# ScalarDomain and evaluates with numpy instead, so the rules stay numpy's.

#: what a scalar evaluation raises where numpy would return inf or NaN
ScalarDomain = (ArithmeticError, ValueError)


def _sign(v: float) -> float:
    if v != v:  # NaN, as np.sign
        return v
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


_SCALAR_FUNCTIONS = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt, "exp": math.exp,
    "log": math.log, "abs": abs, "arcsin": math.asin, "arccos": math.acos, "arctan": math.atan,
    "arctan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
    "sign": _sign,
}


def _scalar_closure(node: Node, index: dict[str, int]):
    """A function of the tuple of variable values computing ``node`` in floats."""
    if isinstance(node, Const):
        value = float(node.value)
        return lambda _a: value
    if isinstance(node, Var):
        i = index[node.name]
        return lambda a: a[i]
    if isinstance(node, Neg):
        f = _scalar_closure(node.arg, index)
        return lambda a: -f(a)
    if isinstance(node, Sum):
        (op0, t0), *rest = node.items
        first = _scalar_closure(t0, index)
        if op0 == "-":
            f0 = first
            first = lambda a: -f0(a)  # noqa: E731
        terms = [(op == "+", _scalar_closure(t, index)) for op, t in rest]
        if len(terms) == 1:
            plus, f1 = terms[0]
            if plus:
                return lambda a: first(a) + f1(a)
            return lambda a: first(a) - f1(a)

        def total(a):
            acc = first(a)
            for plus, f in terms:
                acc = acc + f(a) if plus else acc - f(a)
            return acc
        return total
    if isinstance(node, Product):
        (op0, f0), *rest = node.items
        head = _scalar_closure(f0, index)
        if op0 == "/":
            h0 = head
            head = lambda a: 1.0 / h0(a)  # noqa: E731
        factors = [(op == "*", _scalar_closure(f, index)) for op, f in rest]
        if len(factors) == 1:
            times, f1 = factors[0]
            if times:
                return lambda a: head(a) * f1(a)
            return lambda a: head(a) / f1(a)

        def product(a):
            acc = head(a)
            for times, f in factors:
                acc = acc * f(a) if times else acc / f(a)
            return acc
        return product
    if isinstance(node, Pow):
        base = _scalar_closure(node.base, index)
        if isinstance(node.exp, Const) and float(node.exp.value) == 2.0:
            # numpy squares for ** 2; x * x is the same correctly rounded value
            def square(a):
                b = base(a)
                return b * b
            return square
        exp = _scalar_closure(node.exp, index)
        pw = math.pow  # float ** float would return a complex for a negative base
        return lambda a: pw(base(a), exp(a))
    if isinstance(node, Func):
        fn = _SCALAR_FUNCTIONS[node.name]
        args = [_scalar_closure(x, index) for x in node.args]
        if len(args) == 1:
            (g,) = args
            return lambda a: fn(g(a))
        g, h = args
        return lambda a: fn(g(a), h(a))
    raise AssertionError(type(node))  # pragma: no cover


def charge_evaluations(calls: int) -> None:
    """Count ``calls`` evaluations against the innermost ``evaluation_budget``
    (for evaluators that bypass ``Expression.__call__``)."""
    left = getattr(_EVALS, "left", None)
    if left is not None:
        if left < calls:
            raise EvaluationLimit
        _EVALS.left = left - calls


class Expression:
    """A compiled, vectorized expression in named variables; ``order`` is 0
    for the user's text, 1 for a first derivative, 2 for a second..."""

    __slots__ = ("text", "variables", "_root", "_diffs", "order", "_scalar")

    def __init__(self, text: str, variables: tuple[str, ...], root: Node, order: int = 0):
        self.text = text
        self.variables = tuple(variables)
        self._root = root
        self._diffs: dict[str, Expression] = {}
        self.order = order
        self._scalar = None

    @property
    def scalar(self):
        """The expression as a function of a tuple of floats (the variables in
        order) returning a float; it raises one of ``ScalarDomain`` where the
        numpy evaluation would give inf or NaN, and may return NaN or inf
        (inf - inf, an overflowing product). It does not count against an
        ``evaluation_budget`` (see ``charge_evaluations``)."""
        if self._scalar is None:
            self._scalar = _scalar_closure(self._root, {v: i for i, v in enumerate(self.variables)})
        return self._scalar

    @property
    def operations(self) -> int:
        """Operations of one evaluation (nodes of the tree)."""
        return self._root.size

    @property
    def names(self) -> frozenset[str]:
        """The variables the expression actually uses."""
        return self._root.free

    @property
    def is_constant(self) -> bool:
        return not self._root.free

    def __call__(self, **values) -> np.ndarray:
        keys = values.keys()
        if not keys <= set(self.variables):
            unknown = set(values) - set(self.variables)
            raise TypeError(
                f"unknown variable(s) {sorted(unknown)}; expected {list(self.variables)}"
            )
        if not self._root.free <= keys:
            missing = self._root.free - set(values)
            raise TypeError(f"missing value(s) for {sorted(missing)}")
        left = getattr(_EVALS, "left", None)
        if left is not None:
            if left <= 0:
                raise EvaluationLimit
            _EVALS.left = left - 1
        env = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        shapes = {a.shape for a in env.values()}
        # one shape (the common case) needs no broadcasting rules
        shape = (shapes.pop() if len(shapes) == 1 else np.broadcast_shapes(*shapes)) if env else ()
        with np.errstate(all="ignore"):
            out = np.asarray(self._root.ev(env), dtype=float)
        if out.shape != shape:
            out = np.broadcast_to(out, shape).copy()
        return out

    def diff(self, var: str) -> Expression:
        """The symbolic partial derivative with respect to ``var``."""
        if var not in self.variables:
            raise ValueError(
                f"{var!r} is not a variable of {shown(self.text)} ({list(self.variables)})"
            )
        if var not in self._diffs:
            order = self.order + 1
            _BUDGET.left = MAX_DIFF_WORK
            try:
                root = self._root.d(var)
            except _TooComplex:
                raise self._too_complex(order, var) from None
            finally:
                _BUDGET.left = None
            if root.size > MAX_DERIVATIVE_OPS:
                raise self._too_complex(order, var)
            self._diffs[var] = Expression(root.show(), self.variables, root, order)
        return self._diffs[var]

    def _too_complex(self, order: int, var: str) -> ExpressionError:
        what = {1: "first derivatives", 2: "second derivatives"}.get(order, "derivatives")
        return ExpressionError(
            f"expression too complex: its {what} (d/d{var}) need more than "
            f"{MAX_DERIVATIVE_OPS} operations; simplify it (x^3 rather than x*x*x, "
            "fewer factors of sums)"
        )

    def __repr__(self) -> str:
        return f"Expression({self.text!r}, variables={self.variables!r})"

    def __reduce__(self):
        return (_rebuild, (self.text, self.variables, self._root, self.order))


def _rebuild(text, variables, root, order=0):
    return Expression(text, variables, root, order)


# ---------------------------------------------------------------------------
# parsing and validation


class _Source:
    """The normalised text handed to ast, with a map back to user columns."""

    def __init__(self, text: str):
        self.original = text
        chars, cols = [], []
        for i, ch in enumerate(text):
            rep = _CHAR_MAP.get(ch, ch)
            if rep == ch and (ord(ch) > 126 or ord(ch) < 32):
                raise ExpressionError(f"unexpected character {ch!r}", i + 1, ch)
            chars.append(rep)
            cols.extend([i] * len(rep))
        norm = "".join(chars)
        self.lead = len(norm) - len(norm.lstrip(" "))
        self.norm = norm
        self.cols = cols

    def column(self, pos: int) -> int:
        """1-based user column of 0-based position ``pos`` of the parsed text."""
        pos += self.lead
        if pos >= len(self.cols):
            return len(self.original) + 1
        return self.cols[max(pos, 0)] + 1

    def token(self, start: int, end: int) -> str:
        """User text behind the parsed span [start, end)."""
        start += self.lead
        end += self.lead
        if start >= len(self.cols):
            return ""
        a = self.cols[max(start, 0)]
        b = self.cols[min(end, len(self.cols)) - 1] + 1 if end > start else a + 1
        return self.original[a:b]

    def find(self, needle: str, start: int, end: int | None = None) -> int:
        """Position (parsed coordinates) of ``needle`` in [start, end), else start."""
        text = self.norm[self.lead :]
        i = text.find(needle, start, end if end is not None else len(text))
        return start if i < 0 else i


_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_BAD_BINOPS = {
    ast.Mod: "%",
    ast.FloorDiv: "//",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.BitOr: "|",
    ast.BitAnd: "&",
    ast.BitXor: "^",
}
_CMPOPS = {
    ast.Eq: "==",
    ast.NotEq: "!=",
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Is: "is",
    ast.IsNot: "is not",
    ast.In: "in",
    ast.NotIn: "not in",
}
_CONTAINERS = {ast.List: "list", ast.Tuple: "tuple", ast.Set: "set", ast.Dict: "dict"}
_COMPREHENSIONS = (ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)


class _Validator:
    """Collects every refused construct; the leftmost one is reported."""

    def __init__(self, src: _Source, variables: tuple[str, ...]):
        self.src = src
        self.variables = set(variables)
        self.found: list[tuple[int, int, str, str]] = []  # (column, depth, message, token)

    def refuse(self, depth, message, start, end=None, token=None):
        if token is None:
            token = self.src.token(start, end if end is not None else start + 1)
        self.found.append((self.src.column(start), depth, message, token))

    def span(self, node):
        return node.col_offset, node.end_col_offset

    def run(self, tree: ast.Expression) -> None:
        stack = [(tree.body, None, 0)]
        while stack:
            node, parent, depth = stack.pop()
            for child in self.visit(node, parent, depth) or ():
                stack.append((child, node, depth + 1))
        if self.found:
            column, _, message, token = min(self.found, key=lambda f: (f[0], f[1]))
            raise ExpressionError(message, column, token)

    def visit(self, node, parent, depth):
        src = self.src
        start, end = getattr(node, "col_offset", 0), getattr(node, "end_col_offset", 0)
        if isinstance(node, ast.Constant):
            value = node.value
            text = src.token(start, end)
            if isinstance(value, bool) or value is None or value is Ellipsis:
                self.refuse(depth, f"{text!r} is not allowed", start, end)
            elif isinstance(value, complex):
                self.refuse(depth, f"complex number {text!r} is not allowed", start, end)
            elif isinstance(value, str):
                self.refuse(depth, f"string {text} is not allowed", start, end)
            elif isinstance(value, bytes):
                self.refuse(depth, f"bytes {text} are not allowed", start, end)
            elif isinstance(value, int | float):
                try:
                    ok = math.isfinite(float(value))
                except OverflowError:
                    ok = False
                if not ok:
                    self.refuse(depth, f"number {text!r} is too large", start, end)
            else:  # pragma: no cover - no other literal kinds exist
                self.refuse(depth, f"literal {text!r} is not allowed", start, end)
            return ()
        if isinstance(node, ast.Name):
            name = node.id
            called = isinstance(parent, ast.Call) and parent.func is node
            if name in self.variables or name in CONSTANTS:
                if called:
                    self.refuse(depth, f"'{name}' is not a function", start, end)
            elif name in FUNCTIONS or name in ALIASES:
                if not called:
                    self.refuse(
                        depth, f"function '{name}' must be called, e.g. {name}(x)", start, end
                    )
            else:
                self.refuse(depth, f"unknown name '{name}'", start, end)
            return ()
        if isinstance(node, ast.BinOp):
            sym = _BINOPS.get(type(node.op))
            if sym is None:
                sym = _BAD_BINOPS.get(type(node.op), type(node.op).__name__)
                at = src.find(sym, node.left.end_col_offset, node.right.col_offset)
                self.refuse(depth, f"operator '{sym}' is not allowed", at, at + len(sym))
            return (node.right, node.left)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                self.refuse(depth, "operator 'not' is not allowed", start, start + 3)
            elif isinstance(node.op, ast.Invert):
                self.refuse(depth, "operator '~' is not allowed", start)
            return (node.operand,)
        if isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and (func.id in FUNCTIONS or func.id in ALIASES):
                name = ALIASES.get(func.id, func.id)
                for kw in node.keywords:
                    kstart = kw.col_offset
                    label = f"{kw.arg}=" if kw.arg else "**"
                    self.refuse(
                        depth + 1,
                        f"keyword argument '{label}' is not allowed",
                        kstart,
                        kstart + len(label),
                    )
                starred = any(isinstance(a, ast.Starred) for a in node.args)
                arity = FUNCTIONS[name][1]
                if not starred and not node.keywords and len(node.args) != arity:
                    plural = "argument" if arity == 1 else "arguments"
                    self.refuse(
                        depth,
                        f"{func.id}() takes {arity} {plural}, got {len(node.args)}",
                        func.col_offset,
                        func.end_col_offset,
                    )
            elif not isinstance(
                func, ast.Name | ast.Attribute | ast.Subscript | ast.Call | ast.Lambda
            ):
                self.refuse(
                    depth,
                    f"{src.token(*self.span(func))!r} is not a function",
                    func.col_offset,
                    func.end_col_offset,
                )
            children = [func] + list(node.args) + [kw.value for kw in node.keywords]
            return reversed(children)
        if isinstance(node, ast.Attribute):
            dot = src.find(".", node.value.end_col_offset, end)
            hint = ""
            if (
                isinstance(node.value, ast.Name)
                and node.value.id in ("np", "numpy", "math")
                and (node.attr in FUNCTIONS or node.attr in ALIASES or node.attr in CONSTANTS)
            ):
                hint = f" (write {node.attr}(...) without '{node.value.id}.')"
                if node.attr in CONSTANTS:
                    hint = f" (write {node.attr} without '{node.value.id}.')"
            self.refuse(depth, f"attribute access '.{node.attr}' is not allowed{hint}", dot, end)
            # a bare name in front of the dot (np, sin, x) is not reported on its own
            return () if isinstance(node.value, ast.Name) else (node.value,)
        if isinstance(node, ast.Subscript):
            at = src.find("[", node.value.end_col_offset, end)
            self.refuse(depth, "subscript '[...]' is not allowed", at, at + 1)
            return (node.slice, node.value)
        if isinstance(node, ast.Compare):
            sym = _CMPOPS.get(type(node.ops[0]), "?")
            first = sym.split()[0]
            at = src.find(first, node.left.end_col_offset, node.comparators[0].col_offset)
            self.refuse(depth, f"comparison '{sym}' is not allowed", at, at + len(first))
            return reversed([node.left] + list(node.comparators))
        if isinstance(node, ast.BoolOp):
            sym = "and" if isinstance(node.op, ast.And) else "or"
            at = src.find(sym, node.values[0].end_col_offset, node.values[1].col_offset)
            self.refuse(depth, f"boolean operator '{sym}' is not allowed", at, at + len(sym))
            return reversed(node.values)
        if isinstance(node, ast.IfExp):
            at = src.find("if", node.body.end_col_offset, node.test.col_offset)
            self.refuse(depth, "conditional expression 'if ... else' is not allowed", at, at + 2)
            return (node.orelse, node.test, node.body)
        if isinstance(node, ast.NamedExpr):
            at = src.find(":=", node.target.end_col_offset, node.value.col_offset)
            self.refuse(depth, "assignment ':=' is not allowed", at, at + 2)
            return (node.value,)
        if isinstance(node, ast.Lambda):
            self.refuse(depth, "lambda is not allowed", start, start + 6)
            return ()
        if isinstance(node, _COMPREHENSIONS):
            self.refuse(
                depth, f"comprehension {src.token(start, end)!r} is not allowed", start, start + 1
            )
            return ()
        if isinstance(node, tuple(_CONTAINERS)):
            kind = _CONTAINERS[type(node)]
            text = src.token(start, end)
            shown = text if len(text) <= 20 else text[:17] + "..."
            self.refuse(depth, f"{kind} {shown!r} is not allowed", start, start + 1)
            return ()
        if isinstance(node, ast.Starred):
            self.refuse(depth, "starred expression '*' is not allowed", start, start + 1)
            return (node.value,)
        if isinstance(node, ast.JoinedStr | ast.FormattedValue):
            self.refuse(depth, f"f-string {src.token(start, end)} is not allowed", start, start + 1)
            return ()
        if isinstance(node, ast.Yield | ast.YieldFrom | ast.Await):
            word = {ast.Yield: "yield", ast.YieldFrom: "yield from", ast.Await: "await"}[type(node)]
            at = src.find(word.split()[0], start, end)
            self.refuse(depth, f"'{word}' is not allowed", at, at + len(word.split()[0]))
            return ()
        self.refuse(
            depth, f"{type(node).__name__} {src.token(start, end)!r} is not allowed", start, end
        )
        return ()


class _Converter:
    """Turns a validated ast into evaluation nodes, flattening +/- and */ chains."""

    def __init__(self, src: _Source):
        self.src = src

    def too_deep(self, node):
        start = node.col_offset
        return ExpressionError(
            f"expression nested too deeply (more than {MAX_DEPTH} levels)",
            self.src.column(start),
            self.src.token(start, node.end_col_offset),
        )

    def conv(self, node, depth: int) -> Node:
        if depth > MAX_DEPTH:
            raise self.too_deep(node)
        if isinstance(node, ast.Constant):
            return Const(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in CONSTANTS:
                return Const(CONSTANTS[node.id])
            return Var(node.id)
        if isinstance(node, ast.UnaryOp):
            inner = self.conv(node.operand, depth + 1)
            if isinstance(node.op, ast.UAdd):
                return inner
            return Const(-inner.value) if isinstance(inner, Const) else Neg(inner)
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op is ast.Pow:
                return Pow(self.conv(node.left, depth + 1), self.conv(node.right, depth + 1))
            group = (ast.Add, ast.Sub) if op in (ast.Add, ast.Sub) else (ast.Mult, ast.Div)
            items = []
            while isinstance(node, ast.BinOp) and type(node.op) in group:  # walk the left spine
                items.append((_BINOPS[type(node.op)], node.right))
                node = node.left
            first = "+" if group[0] is ast.Add else "*"
            items.append((first, node))
            items.reverse()
            converted = [(o, self.conv(n, depth + 1)) for o, n in items]
            if first == "+":
                return Sum(converted)
            return Product(_merge_equal_factors(converted))
        if isinstance(node, ast.Call):
            name = ALIASES.get(node.func.id, node.func.id)
            return Func(name, [self.conv(a, depth + 1) for a in node.args])
        raise AssertionError(type(node))  # pragma: no cover - the validator refused it


def _merge_equal_factors(items: list[tuple[str, Node]]) -> list[tuple[str, Node]]:
    """Equal factors of a product as one power: x*x*x -> x**3.

    The product rule makes a product of n factors cost n^2 operations in its
    first derivatives and n^3 in its second; a power costs a constant. Only
    multiplied factors are merged, so x/x keeps its 0/0 at x = 0."""
    counts: dict[str, list] = {}
    order = []
    for op, f in items:
        if op != "*" or isinstance(f, Const):
            order.append((op, f))
            continue
        key = f.show()
        if key not in counts:
            counts[key] = [f, 0]
            order.append(key)
        counts[key][1] += 1
    if len(counts) == sum(c for _, c in counts.values()):
        return items
    out = []
    for entry in order:
        if isinstance(entry, str):
            f, k = counts[entry]
            out.append(("*", f if k == 1 else Pow(f, Const(float(k)))))
        else:
            out.append(entry)
    return out


# an expression with its derivatives retains at most ~0.5 MB (MAX_DERIVATIVE_OPS):
# 256 of them bound the cache to ~130 MB however hostile the texts typed
@functools.lru_cache(maxsize=256)
def _compile(text: str, variables: tuple[str, ...]) -> Expression:
    if len(text) > MAX_LENGTH:
        raise ExpressionError(
            f"expression too long ({len(text)} characters, at most {MAX_LENGTH})",
            MAX_LENGTH + 1,
            text[MAX_LENGTH : MAX_LENGTH + 10],
        )
    src = _Source(text)
    if not src.norm.strip():
        raise ExpressionError("empty expression")
    level = 0
    for i, ch in enumerate(src.norm):
        if ch == "(":
            level += 1
            if level > MAX_DEPTH:
                raise ExpressionError(
                    f"parentheses nested deeper than {MAX_DEPTH}", src.cols[i] + 1, "("
                )
        elif ch == ")":
            level -= 1
    body = src.norm[src.lead :]
    try:
        tree = ast.parse(body, mode="eval")
    except SyntaxError as exc:
        offset = exc.offset or 0
        if offset <= 0 or offset > len(body):
            raise ExpressionError(
                f"{exc.msg} (at the end of the expression)", len(text) + 1, ""
            ) from None
        token = src.token(offset - 1, offset)
        raise ExpressionError(
            f"{exc.msg} (near {token!r})", src.column(offset - 1), token
        ) from None
    except (RecursionError, MemoryError):
        raise ExpressionError(
            f"expression nested too deeply (more than {MAX_DEPTH} levels)"
        ) from None
    _Validator(src, variables).run(tree)
    root = _Converter(src).conv(tree.body, 1)
    return Expression(text, variables, root)


def compile_expression(text: str, variables: tuple[str, ...] = ("x", "y", "z")) -> Expression:
    """Compile user text into a vectorized :class:`Expression` in ``variables``.

    Raises :class:`ExpressionError` (a :class:`SurfaceError`) naming the
    offending token and its column for anything outside the whitelist.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be text, got {type(text).__name__}")
    variables = tuple(variables)
    for v in variables:
        if not v.isidentifier() or v in FUNCTIONS or v in ALIASES or v in CONSTANTS:
            raise ValueError(f"{shown(v)} cannot be a variable name")
    return _compile(text, variables)


def constant_value(value, what: str = "value") -> float:
    """A number given as a number or as constant text such as ``"-pi/3"``,
    at most MAX_NUMBER in magnitude."""
    if isinstance(value, bool):
        raise SurfaceError(f"{what} must be a number, got {shown(value)}")
    if isinstance(value, int | float):
        try:
            out = float(value)
        except OverflowError:
            raise SurfaceError(
                f"{what} must be a finite number, got an integer of {value.bit_length()} bits"
            ) from None
    elif isinstance(value, str):
        try:
            out = float(compile_expression(value, ())())
        except ExpressionError as exc:
            raise ExpressionError(f"{what}: {exc.message}", exc.column, exc.token) from None
    else:
        raise SurfaceError(
            f"{what} must be a number or constant text like 'pi/3', got {shown(value)}"
        )
    if not math.isfinite(out):
        raise SurfaceError(f"{what} must be finite, got {shown(value)}")
    if abs(out) > MAX_NUMBER:
        raise SurfaceError(f"{what} must lie in [-{MAX_NUMBER:g}, {MAX_NUMBER:g}], got {out:g}")
    return out
