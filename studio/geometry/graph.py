"""Shared machinery of surfaces that are graphs x = X(y, z) over a domain D
given by a membership test: the implicit, explicit and revolution forms.

D is found by rays from its centre O: along each ray the first point where the
membership test fails is bracketed on a grid and then bisected to the last
floating-point step, so ``rim_point`` is exact to rounding. The boundary
polyline is made of such rim points, refined where it bends.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from studio.geometry.errors import shown
from studio.geometry.expr import (
    MAX_NUMBER,
    Expression,
    ExpressionError,
    compile_expression,
    constant_value,
)
from studio.geometry.surface import Domain, Surface, SurfaceError

BOUNDARY_POINTS = 400  #: rim points of the first pass of the boundary polyline
#: mm per equation unit; beyond these the mm coordinates under- or overflow
#: long before a ribbon could be cut
SCALE_RANGE = (1e-6, 1e6)
#: D's area below this fraction of its circumscribed disc's is a line or a point
MIN_AREA_FRACTION = 1e-6
_MARCH = 256  # samples along a ray when bracketing the rim


def unit_normals(g: np.ndarray) -> np.ndarray:
    """-g / |g| row-wise; infinite components dominate (a vertical tangent
    written with an infinite derivative); NaN where g vanishes."""
    g = np.asarray(g, dtype=float)
    if np.isfinite(g).all():  # the common case, in fewer passes (the same values)
        with np.errstate(all="ignore"):
            n = np.linalg.norm(g, axis=-1, keepdims=True)
            if np.isfinite(n).all() and (n > 0).all():
                return -g / n
    inf = np.isinf(g)
    rows = np.any(inf, axis=-1, keepdims=True)
    g = np.where(rows, np.where(inf, np.sign(g), 0.0), g)
    with np.errstate(all="ignore"):
        n = np.linalg.norm(g, axis=-1, keepdims=True)
        huge = np.isinf(n) & np.all(np.isfinite(g), axis=-1, keepdims=True)
        if huge.any():  # |g| beyond 1e154 overflows its square: scale those rows first
            m = np.max(np.abs(g), axis=-1, keepdims=True)
            g = np.where(huge, g / np.where(huge, m, 1.0), g)
            n = np.where(huge, np.linalg.norm(g, axis=-1, keepdims=True), n)
        out = -g / n
    return np.where(n > 0, out, np.nan)


def ray_exit(
    inside,
    center,
    angles,
    start: float,
    what: str = "surface",
    unbounded: str = "is the domain unbounded? restrict it with a region",
):
    """Distance along each ray from ``center`` at ``angles`` to where the
    membership test ``inside(y, z) -> bool array`` first turns false (after
    first turning true, if the centre lies outside). Returns (distances,
    star) where star is False for rays that re-enter D later."""
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    cy, cz = float(center[0]), float(center[1])

    def test(t):  # t (M,) or (M, K)
        t = np.asarray(t, dtype=float)
        dy = d[:, 0].reshape((-1,) + (1,) * (t.ndim - 1))
        dz = d[:, 1].reshape((-1,) + (1,) * (t.ndim - 1))
        return np.asarray(inside(cy + t * dy, cz + t * dz), dtype=bool)

    far = np.full(len(angles), float(start))
    for _ in range(60):
        out = ~test(far)
        if out.all():
            break
        far = np.where(out, far, 2.0 * far)
    else:
        bad = float(angles[np.argmin(out)])
        raise SurfaceError(
            f"{what}: the ray from the centre at angle {bad:.4g} rad never leaves D ({unbounded})"
        )
    steps = np.linspace(0.0, 1.0, _MARCH + 1)
    t = far[:, None] * steps[None, :]
    ins = test(t)
    entered = np.maximum.accumulate(ins, axis=1)
    exited = entered & ~ins
    if not exited.any(axis=1).all():
        bad = float(angles[np.argmin(exited.any(axis=1))])
        raise SurfaceError(f"{what}: the ray from the centre at angle {bad:.4g} rad never enters D")
    k = np.argmax(exited, axis=1)
    rows = np.arange(len(angles))
    lo, hi = t[rows, k - 1], t[rows, k]
    after = ins & (np.arange(_MARCH + 1)[None, :] > k[:, None])
    star = ~after.any(axis=1) & ins[:, 0]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        live = (mid > lo) & (mid < hi)
        if not live.any():
            break
        m = test(mid)
        lo = np.where(live & m, mid, lo)
        hi = np.where(live & ~m, mid, hi)
    return lo, star


def field_expression(text, variables: tuple[str, ...], field: str, order: int = 2) -> Expression:
    """``text`` compiled, with its derivatives up to ``order`` built now.

    Built here rather than on first use so that an expression whose
    derivatives are too complex is refused when the surface is made, naming
    the spec key ``field``, instead of in the middle of a design or a solve.
    """
    try:
        expr = compile_expression(text, variables)
        layer = [expr]
        for _ in range(order):
            layer = [d.diff(v) for d in layer for v in variables]
    except ExpressionError as exc:
        raise exc.in_field(field) from None
    return expr


def refine_boundary(rim_distance, center, n: int = BOUNDARY_POINTS, rel_tol: float = 2e-4):
    """Closed CCW polyline of rim points at angles from ``center``, refined
    where the chord strays from the rim by more than rel_tol times the size."""
    angles = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    dist = rim_distance(angles)
    size = float(np.max(dist))
    for _ in range(8):
        a1 = np.append(angles[1:], angles[0] + 2.0 * np.pi)
        mid = 0.5 * (angles + a1)
        dmid = rim_distance(mid)
        p0 = np.column_stack([dist * np.cos(angles), dist * np.sin(angles)])
        p1 = np.roll(p0, -1, axis=0)
        pm = np.column_stack([dmid * np.cos(mid), dmid * np.sin(mid)])
        chord = p1 - p0
        cross = chord[:, 0] * (pm[:, 1] - p0[:, 1]) - chord[:, 1] * (pm[:, 0] - p0[:, 0])
        dev = np.abs(cross) / np.maximum(np.hypot(chord[:, 0], chord[:, 1]), 1e-300)
        bad = dev > rel_tol * size
        if not bad.any() or len(angles) > 4 * n:
            break
        angles = np.concatenate([angles, mid[bad]])
        dist = np.concatenate([dist, dmid[bad]])
        order = np.argsort(angles)
        angles, dist = angles[order], dist[order]
    pts = np.column_stack([center[0] + dist * np.cos(angles), center[1] + dist * np.sin(angles)])
    return pts


def as_pair(value, what: str) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise SurfaceError(f"{what} must be a pair [low, high], got {shown(value)}") from None
    lo, hi = constant_value(a, f"{what}[0]"), constant_value(b, f"{what}[1]")
    if not lo < hi:
        raise SurfaceError(f"{what} must have low < high, got {shown(value)}")
    return lo, hi


#: smallest positive size (extent, height, scale) a spec may give, equation units
MIN_POSITIVE = 1e-6
#: characters of a surface's name (it starts every message about the surface)
MAX_NAME = 80
#: inequalities of a region (each is evaluated at every membership test)
MAX_REGION = 16


def positive(value, what: str) -> float:
    v = constant_value(value, what)
    if not v > 0:
        raise SurfaceError(f"{what} must be positive, got {shown(value)}")
    if v < MIN_POSITIVE:
        raise SurfaceError(f"{what} must be at least {MIN_POSITIVE:g}, got {v:g}")
    return v


def surface_name(name) -> str:
    """A surface's display name, refused when it could not head a one-line message."""
    text = str(name)
    if len(text) > MAX_NAME or not text.isprintable():
        shown = repr(text[:20]) + ("..." if len(text) > 20 else "")
        raise SurfaceError(
            f"name must be at most {MAX_NAME} printable characters on one line, got {shown} "
            f"({len(text)} characters)"
        )
    return text


def nonfinite_reason(value: float, where: str) -> str:
    """Why a value of an expression at ``where`` is unusable, in words (NaN or infinite)."""
    if math.isnan(value):
        return f"is not a real number at {where} (NaN: 0/0, sqrt or log of a negative, inf - inf)"
    sign = "+" if value > 0 else "-"
    return f"is {sign}infinite at {where} (an overflow, log(0) or a division by zero)"


_CMP = ("<=", ">=", "<", ">")


def _split_comparisons(text: str):
    """Split 'a <= b < c' at top-level comparison signs: parts and ops, with
    each part's start offset."""
    parts, ops, depth, i, start = [], [], 0, 0, 0
    while i < len(text):
        ch = text[i]
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif depth == 0 and ch in "<>=!":
            op = text[i : i + 2] if text[i : i + 2] in ("<=", ">=", "==", "!=") else ch
            if op in ("==", "!=", "="):
                raise ExpressionError(f"use <, <=, > or >= here, not '{op}'", i + 1, op)
            parts.append((start, text[start:i]))
            ops.append(op)
            i += len(op)
            start = i
            continue
        i += 1
    parts.append((start, text[start:]))
    return parts, ops


def _padded(start: int, part: str) -> str:
    # keep the user's columns: blank out everything before the part
    return "(" + " " * max(start - 1, 0) + part + ")" if start else part


def compile_inequalities(text: str, variables: tuple[str, ...]) -> list[Expression]:
    """Compile 'lhs <= rhs' (or a chain 'a <= b <= c', or a bare expression
    meaning 'expr <= 0') into expressions G with G <= 0 where it holds."""
    if not isinstance(text, str):
        raise SurfaceError(f"a region must be text like 'y^2 + z^2 <= 1', got {shown(text)}")
    try:
        parts, ops = _split_comparisons(text)
        exprs = [compile_expression(_padded(s, p), variables) for s, p in parts]
        if not ops:
            return exprs
        out = []
        for op, lhs, rhs in zip(ops, exprs, exprs[1:], strict=False):
            a, b = (lhs, rhs) if op in ("<", "<=") else (rhs, lhs)
            g = f"({a.text}) - ({b.text})"
            out.append(compile_expression(g, variables))
    except ExpressionError as exc:
        raise exc.in_field("region") from None
    return out


def parse_side(text: str) -> tuple[str, str, float]:
    """'x > 0' (or '0 < x', 'x >= -1.5', 'x < 0') -> (variable, op, value),
    normalised so the variable is on the left."""
    if not isinstance(text, str):
        raise SurfaceError(f"the side condition must be text like 'x > 0', got {shown(text)}")
    parts, ops = _split_comparisons(text)
    if len(ops) != 1:
        raise SurfaceError(
            f"the side condition must be one comparison like 'x > 0', got {shown(text)}"
        )
    (s0, left), (s1, right) = parts
    op = ops[0]
    flip = {"<": ">", ">": "<", "<=": ">=", ">=": "<="}
    left, right = left.strip(), right.strip()
    if left in ("x", "y", "z"):
        var, num = left, right
    elif right in ("x", "y", "z"):
        var, num, op = right, left, flip[op]
    else:
        raise SurfaceError(
            f"the side condition {shown(text)} must compare a variable (x) with a number, "
            "like 'x > 0'"
        )
    if var != "x":
        raise SurfaceError(
            f"the side condition {shown(text)} must bound x, the out-of-plane coordinate "
            "(put conditions on y and z into the region)"
        )
    return var, op, constant_value(num, f"side condition {shown(text)}")


class GraphSurface(Surface):
    """A graph over D described in equation units, drawn and queried in mm
    (physical = scale * equation coordinates)."""

    kind = "graph"

    def __init__(
        self,
        scale: float = 1.0,
        center=None,
        name: str | None = None,
        region=None,
        extent: float | None = None,
    ):
        self.scale = positive(scale, "scale")
        if not SCALE_RANGE[0] <= self.scale <= SCALE_RANGE[1]:
            raise SurfaceError(
                f"scale must lie in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}] mm per unit, "
                f"got {shown(scale)}"
            )
        if name is not None:
            self.name = surface_name(name)
        self._region_text = region
        if region is None:
            texts = []
        elif isinstance(region, str):
            texts = [region]
        elif isinstance(region, list | tuple):
            texts = list(region)
        else:
            raise SurfaceError(
                f"region must be an inequality like 'y^2 + z^2 <= 1' or a list of them, "
                f"got {shown(region)}"
            )
        if len(texts) > MAX_REGION:
            raise SurfaceError(f"region: at most {MAX_REGION} inequalities, got {len(texts)}")
        self._region_named = [(t, g) for t in texts for g in compile_inequalities(t, ("y", "z"))]
        self._region = [g for _, g in self._region_named]
        self._center_given = None if center is None else as_point(center, "center")
        self._extent_given = extent
        self._extent = self._default_extent() if extent is None else positive(extent, "extent")

    # -- to be provided: inside test in equation units, lift in equation units

    def _inside_eq(self, y, z) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _region_ok(self, y, z) -> np.ndarray:
        ok = np.ones(np.broadcast_shapes(np.shape(y), np.shape(z)), dtype=bool)
        for g in self._region:
            ok &= g(y=y, z=z) <= 0.0
        return ok

    def _default_extent(self) -> float:
        """A first guess of D's size, equation units (rays start there and double)."""
        return 1.0

    def _default_center(self) -> tuple[float, float]:
        return (0.0, 0.0)

    @functools.cached_property
    def _center_eq(self) -> np.ndarray:
        c = self._center_given if self._center_given is not None else self._default_center()
        c = np.asarray(c, dtype=float)
        problem = self._centre_problem(c[0], c[1])
        if problem:
            raise SurfaceError(f"{self.name}: {problem}")
        if not bool(self._inside_eq(c[0], c[1])):
            raise SurfaceError(
                f"{self.name}: the centre ({c[0]:g}, {c[1]:g}) is not in the domain D"
                + self._outside_hint()
            )
        return c

    def _outside_hint(self) -> str:
        return ""

    def _unbounded_hint(self) -> str:
        return "is the domain unbounded? restrict it with a region"

    def _centre_problem(self, y: float, z: float) -> str | None:
        """Why the expressions cannot be evaluated at the centre (y, z), equation units."""
        for text, g in self._region_named:
            v = float(g(y=y, z=z))
            if not math.isfinite(v):
                return f"region {shown(text)} {nonfinite_reason(v, f'(y, z) = ({y:g}, {z:g})')}"
        return None

    def liftable(self, y, z) -> np.ndarray:
        """Where ``lift`` is finite (bool); forms with a costly lift answer
        it without computing the height."""
        return np.isfinite(np.asarray(self.lift(y, z), dtype=float))

    def inside(self, y, z) -> np.ndarray:
        """Exact membership of (y, z) in D (mm), closed."""
        s = self.scale
        return self._inside_eq(np.asarray(y, dtype=float) / s, np.asarray(z, dtype=float) / s)

    def rim_distances(self, angles) -> np.ndarray:
        c = self._center_eq * self.scale
        d, _ = ray_exit(
            self.inside, c, angles, self._extent * self.scale, self.name, self._unbounded_hint()
        )
        return d

    def rim_points(self, angles) -> np.ndarray:
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        c = self._center_eq * self.scale
        d = self.rim_distances(angles)
        return np.column_stack([c[0] + d * np.cos(angles), c[1] + d * np.sin(angles)])

    def rim_point(self, angle: float) -> np.ndarray:
        return self.rim_points([float(angle)])[0]

    @functools.cached_property
    def domain(self) -> Domain:
        c = self._center_eq * self.scale
        angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        _, star = ray_exit(
            self.inside, c, angles, self._extent * self.scale, self.name, self._unbounded_hint()
        )
        if not star.all():
            bad = float(angles[np.argmin(star)])
            raise SurfaceError(
                f"{self.name}: D is not star-shaped about its centre ({c[0]:g}, {c[1]:g}) mm: "
                f"the ray at angle {bad:.3g} rad leaves and re-enters it; give another centre "
                "or restrict D with a region"
            )
        boundary = refine_boundary(self.rim_distances, c)
        reach = float(np.max(np.hypot(boundary[:, 0] - c[0], boundary[:, 1] - c[1])))
        if reach > MAX_NUMBER * self.scale:
            raise SurfaceError(
                f"{self.name}: D reaches {reach / self.scale:.3g} equation units from its centre, "
                f"beyond {MAX_NUMBER:g}: restrict it with a region"
            )
        y, z = boundary[:, 0], boundary[:, 1]
        area = 0.5 * abs(float(np.dot(y, np.roll(z, -1)) - np.dot(z, np.roll(y, -1))))
        if not area > MIN_AREA_FRACTION * math.pi * reach**2:
            raise SurfaceError(
                f"{self.name}: D has no area (it is a point or a line: largest radius "
                f"{reach:.3g} mm, area {area:.3g} mm^2); check F and the region"
            )
        return Domain(boundary=boundary, center=c.copy())

    @property
    def region(self):
        return self._region_text

    def _common_spec(self) -> dict:
        out = {"scale": self.scale}
        if self._region_text is not None:
            out["region"] = self._region_text
        if self._center_given is not None:
            out["center"] = [float(v) for v in self._center_given]
        if self._extent_given is not None:
            out["extent"] = self._extent_given
        if self.name != type(self).name:
            out["name"] = self.name
        return out

    # -- implicit form F(p) = F_eq(p / scale); grad and hessian in mm

    def normal(self, points: np.ndarray) -> np.ndarray:
        return unit_normals(self.grad(points))

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def as_point(value, what: str) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise SurfaceError(f"{what} must be a pair [y, z], got {shown(value)}") from None
    return constant_value(a, f"{what}[0]"), constant_value(b, f"{what}[1]")


def stack_last(parts, shape) -> np.ndarray:
    """Arrays (or scalars) broadcast to ``shape`` and stacked on a new last
    axis: np.stack(np.broadcast_arrays(*parts), axis=-1) in one assignment each."""
    out = np.empty(tuple(shape) + (len(parts),))
    for i, v in enumerate(parts):
        out[..., i] = v
    return out


def split_points(points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=float)
    if p.shape[-1] != 3:
        raise SurfaceError(f"points must have shape (N, 3), got {p.shape}")
    return p[..., 0], p[..., 1], p[..., 2]


def isfinite_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def nan_safe(fn, x, y, z, rel: float = 1e-6):
    """fn(x, y, z) with NaN results replaced by the mean over symmetric
    neighbours p +- h e_i (those pairs that are finite). Symbolic derivatives
    of smooth F such as cos(pi sqrt(y^2 + z^2)) are 0/0 on the axis; the
    symmetric mean is their limit to O(h^2)."""
    x, y, z = (np.asarray(v, dtype=float) for v in (x, y, z))
    if not x.shape == y.shape == z.shape:
        x, y, z = np.broadcast_arrays(x, y, z)
    out = np.array(fn(x, y, z), dtype=float)
    nan = np.isnan(out)
    if not nan.any():
        return out
    bad = nan.reshape(out.shape[: x.ndim] + (-1,)).any(axis=-1)
    bad &= np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    if not bad.any():
        return out
    p = [v[bad] for v in (x, y, z)]
    h = rel * np.maximum(1.0, np.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2))
    total, count = 0.0, 0.0
    for axis in range(3):
        plus = [v + h if i == axis else v for i, v in enumerate(p)]
        minus = [v - h if i == axis else v for i, v in enumerate(p)]
        with np.errstate(all="ignore"):  # inf + -inf is one more pair to drop
            pair = 0.5 * (np.asarray(fn(*plus)) + np.asarray(fn(*minus)))
        ok = np.isfinite(pair)
        total = total + np.where(ok, pair, 0.0)
        count = count + ok
    with np.errstate(invalid="ignore", divide="ignore"):
        out[bad] = np.where(count > 0, total / count, np.nan)
    return out
