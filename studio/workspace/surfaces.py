"""Surfaces as the studio offers them: presets, typed expressions, a drawn
generatrix, their drawing grids and domains, and which strategy designs each
(and why one cannot)."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from studio.workspace.errors import DesignProblem, SurfaceProblem

if TYPE_CHECKING:
    from studio.geometry.surface import Surface


DEFAULT_PRESET = "hemisphere"


GRID_N = 48  # surface drawing grid


_surface_cache: dict[str, Any] = {}


_cache_lock = threading.Lock()  # the live worker resolves surfaces too


def spec_key(spec: Any) -> str:
    return spec if isinstance(spec, str) else json.dumps(spec, sort_keys=True, default=str)


def resolve(spec: Any):
    """The geometry Surface of a preset name or spec (cached: surfaces are immutable)."""
    key = spec_key(spec)
    with _cache_lock:
        surface = _surface_cache.get(key)
    if surface is None:
        from studio.design.errors import DesignError
        from studio.design.surfaces import resolve_surface

        try:
            surface = resolve_surface(spec)
        except DesignError as exc:
            raise DesignProblem(str(exc)) from exc
        with _cache_lock:
            _surface_cache[key] = surface
    return surface


def remember(spec: Any, surface: Surface) -> None:
    """Keep an already compiled ``surface`` as the one of ``spec`` (a typed
    surface the editor compiled need not be compiled again)."""
    with _cache_lock:
        _surface_cache[spec_key(spec)] = surface


def preset_names() -> list[str]:
    from studio.geometry.presets import preset_names as names

    return list(names())


def preset_surface(name: str):
    return resolve(name)


def preset_description(name: str) -> str:
    from studio.geometry.presets import preset_info

    info = preset_info(name)
    return f"{info.title}\n{info.equation_text} (eq. {info.equation})"


def preset_spec(name: str) -> dict:
    """The surface spec of preset ``name`` (what the Expression tab can show)."""
    from studio.geometry.presets import preset_info

    return dict(preset_info(name).spec)


#: the fields of each typed form: (spec key, label, default text)
EXPRESSION_DEFAULTS: dict[str, list[tuple[str, str, str]]] = {
    "implicit": [
        ("F", "F(x, y, z) = 0", "x^2 + y^2 + z^2 - 25^2"),
        ("side", "side condition", "x > 0"),
    ],
    "explicit": [
        ("f", "x = f(y, z)", "20 - (y^2 + z^2)/30"),
        ("y_range", "y range (mm)", "-24, 24"),
        ("z_range", "z range (mm)", "-24, 24"),
    ],
    "parametric": [
        ("x", "x(α, β)", "25*cos(alpha)"),
        ("y", "y(α, β)", "25*sin(alpha)*cos(beta)"),
        ("z", "z(α, β)", "25*sin(alpha)*sin(beta)"),
        ("alpha_range", "α range", "0, pi/2"),
        ("beta_range", "β range", "0, 2*pi"),
        ("plane", "assembly plane x =", ""),
    ],
}


#: fields that may stay empty (then the spec has no such key): the assembly
#: plane a parametric surface is trimmed to and lowered from (eq. 27's x = 0.5)
OPTIONAL_FIELDS = frozenset({"plane"})

#: variables of each expression field (fields not listed are not expressions)
_FIELD_VARIABLES = {
    ("implicit", "F"): ("x", "y", "z"),
    ("explicit", "f"): ("y", "z"),
    ("parametric", "x"): ("alpha", "beta"),
    ("parametric", "y"): ("alpha", "beta"),
    ("parametric", "z"): ("alpha", "beta"),
}


def typed_surface(kind: str, fields: dict[str, str]):
    """A surface from the expression editor's fields (raises SurfaceProblem).

    Each expression field is compiled alone first (the core's compiler), so a
    message names the field and the column in what the designer typed.
    """
    from studio.geometry.expr import ExpressionError, compile_expression

    spec: dict[str, Any] = {"kind": kind}
    for name, text in fields.items():
        text = text.strip()
        if not text and name in OPTIONAL_FIELDS:
            continue
        variables = _FIELD_VARIABLES.get((kind, name))
        if variables is not None:
            try:
                compile_expression(text, variables)
            except ExpressionError as exc:
                raise SurfaceProblem(name, exc.message, exc.column) from exc
            spec[name] = text
        elif name.endswith("_range"):
            parts = [p.strip() for p in text.split(",")]
            if len(parts) != 2 or not all(parts):
                raise SurfaceProblem(name, "a range is two values: low, high")
            spec[name] = parts
        else:
            spec[name] = text
    return _build_surface(spec, first_field=next(iter(fields)))


def revolution_surface(profile: np.ndarray):
    """A surface of revolution from the drawn generatrix (ρ, x) control points."""
    spec = {"kind": "revolution", "control_points": np.asarray(profile, float).tolist()}
    return _build_surface(spec, first_field="control_points")


def generatrix_curve(surface, n: int = 80) -> np.ndarray:
    """(ρ, x) samples of a surface of revolution's generatrix, from its lift
    along the +Y ray from the centre (the core's spline, not the polygon)."""
    c = np.asarray(surface.domain.center, dtype=float)
    rim = np.asarray(surface.rim_point(0.0), dtype=float)
    R = float(np.hypot(*(rim - c)))
    rho = np.linspace(0.0, R, n)
    with np.errstate(all="ignore"):
        x = np.asarray(surface.lift(c[0] + rho, np.full(n, c[1])), dtype=float)
    ok = np.isfinite(x)
    return np.column_stack([rho[ok], x[ok]])


def _build_surface(spec: dict, first_field: str):
    from studio.geometry.expr import ExpressionError
    from studio.geometry.spec import surface_from_spec
    from studio.geometry.surface import SurfaceError

    fields = [k for k in spec if k != "kind"]
    try:
        surface = surface_from_spec(spec)
        surface.domain  # noqa: B018 -- an unusable domain should fail here, not later
    except ExpressionError as exc:
        raise SurfaceProblem(_field_named(str(exc), fields, first_field), exc.message,
                             exc.column) from exc
    except (SurfaceError, ValueError, KeyError, TypeError, ArithmeticError) as exc:
        raise SurfaceProblem(_field_named(str(exc), fields, first_field), str(exc)) from exc
    return surface


def _field_named(message: str, fields: list[str], default: str) -> str:
    """The field a core message is about (it quotes spec keys), else ``default``."""
    for name in fields:
        head = message.split(":")[0]
        if (f"'{name}'" in message or f"{name} " in head or head.strip() == name
                or f" {name} '" in message):  # "plane '2' lies above ...": the value quoted
            return name
    if "side" in fields and "side condition" in message:
        return "side"
    return default


def surface_spec(surface) -> Any:
    spec = getattr(surface, "spec", None)
    return spec() if callable(spec) else spec


def surface_grid(spec_or_surface: Any, n: int = GRID_N):
    """(X, Y, Z) drawing grid of the surface (NaN outside D)."""
    surface = _as_surface(spec_or_surface)
    return surface.grid(n)


def domain_drawing(spec_or_surface: Any):
    """(boundary (M, 2), clamp callback) of the surface's domain D."""
    surface = _as_surface(spec_or_surface)
    domain = surface.domain

    def clamp(y: float, z: float) -> tuple[float, float, bool]:
        cy, cz = domain.clamp(y, z)
        cy, cz = float(cy), float(cz)
        return cy, cz, (abs(cy - y) + abs(cz - z)) > 1e-9

    return np.asarray(domain.boundary, dtype=float), clamp


def rim_snap(spec_or_surface: Any):
    """snap(y, z) -> (y, z) mm: the point of the boundary of D on the ray from
    D's centre through (y, z), where an end handle (A, D) of a caged ribbon lives."""
    from studio.design.surfaces import rim_points

    surface = _as_surface(spec_or_surface)
    c = np.asarray(surface.domain.center, dtype=float)

    def snap(y: float, z: float) -> tuple[float, float]:
        if math.hypot(y - c[0], z - c[1]) < 1e-12:
            return float(y), float(z)  # no ray through the centre itself
        p = rim_points(surface, [math.atan2(z - c[1], y - c[0])])[0]
        return float(p[0]), float(p[1])

    return snap


def _as_surface(spec_or_surface: Any):
    if isinstance(spec_or_surface, str | dict):
        return resolve(spec_or_surface)
    return spec_or_surface


#: why a preset of a strategy not built yet cannot be designed (its paper section)
STRATEGY_MISSING = {
    "general": "needs the sliced strategy for open surfaces (Sec. 3): no central point, "
               "not built yet",
}


def preset_strategy(name: str) -> str:
    """The strategy the paper designs preset ``name`` with: central, caged or sliced."""
    from studio.design.strategy import ALIASES
    from studio.geometry.presets import preset_info

    # the paper's class "general" (Sec. 3) is designed by the sliced strategy
    strategy = str(preset_info(name).strategy)
    return ALIASES.get(strategy, strategy)


def preset_problem(name: str) -> str | None:
    """Why the studio cannot design preset ``name`` yet (None: it can)."""
    from studio.design.strategy import strategies

    strategy = preset_strategy(name)
    if strategy == "sliced":
        # the quick refusal of a surface no slice can bond to (eqs. 27, 29);
        # the rest of the sliced layout is checked when it is designed
        from studio.design.sliced import ground_problem

        problem = ground_problem(resolve(name))
        return None if problem is None else f"not designable: {problem}"
    if strategy in strategies():
        return None
    return "not designable yet: " + STRATEGY_MISSING.get(strategy, f"needs the {strategy} "
                                                          "strategy, not built yet")


def strategy_for(surface_spec_value: Any, n_ribbons: int = 8) -> str:
    """The strategy the studio designs a surface with: a preset's own (when it
    is built; else central, whose build then says why it cannot), a typed
    surface of revolution central, a typed open surface (part of its rim in
    the air) sliced, any other typed surface caged."""
    from studio.design.strategy import strategies

    if isinstance(surface_spec_value, str):
        name = preset_strategy(surface_spec_value)
        return name if name in strategies() else "central"
    from studio.design.surfaces import symmetry_problem

    try:
        central = symmetry_problem(_as_surface(surface_spec_value), int(n_ribbons)) is None
    except Exception:  # noqa: BLE001 - a surface whose rim or lift cannot be evaluated: its build says so
        central = True
    if central:
        return "central"
    from studio.design.sliced import is_open

    try:
        return "sliced" if is_open(_as_surface(surface_spec_value)) else "caged"
    except Exception:  # noqa: BLE001 - as above: the caged build then says why
        return "caged"


def design_problem(surface: Any, n_ribbons: int) -> str | None:
    """Why the studio cannot design ``surface`` (a preset name or a Surface)
    with ``n_ribbons`` ribbons; None when it can. A typed surface of
    revolution gets the central strategy, an open one the sliced strategy,
    any other the caged one: the reason is then that layout's first problem
    on it."""
    if isinstance(surface, str):
        return preset_problem(surface)
    try:
        name = strategy_for(surface, n_ribbons)
        if name == "central":
            from studio.design.surfaces import symmetry_problem

            return symmetry_problem(_as_surface(surface), int(n_ribbons))
        from studio.design.strategy import strategy_named

        strategy = strategy_named(name)
        spec = surface_spec(surface)
        design = strategy.default_design(spec if spec is not None else surface)
        # a sliced design's ribbons are its slices and the connector
        count = ({"n_slices": int(n_ribbons) - 1} if name == "sliced"
                 else {"n_ribbons": int(n_ribbons)})
        design = dataclasses.replace(design, **count)
        problems = strategy.check(design, _as_surface(surface))
    except DesignProblem as exc:
        return str(exc)
    except Exception as exc:  # noqa: BLE001 - a surface whose rim or lift cannot be evaluated
        return f"its rim or lift cannot be evaluated ({exc})"
    return f"the {name} strategy: {problems[0]}" if problems else None
