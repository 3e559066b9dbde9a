"""Surfaces as the design package sees them: resolved from a preset name or a
spec, and checked for the rotational symmetry the central strategy needs."""

from __future__ import annotations

import math
import weakref

import numpy as np

from studio.design.errors import DesignError
from studio.geometry import presets
from studio.geometry.errors import shown
from studio.geometry.graph import GraphSurface


def resolve_surface(spec):
    """A Surface from a preset name (str) or a surface spec (dict), its domain
    D already found: a surface whose D is unbounded, degenerate or not
    star-shaped is refused here, as a DesignError, not in the middle of a design."""
    try:
        if isinstance(spec, str):
            surface = presets.load_preset(spec)
        elif isinstance(spec, dict):
            surface = presets.surface_from_spec(spec)
        else:
            raise DesignError(
                f"surface must be a preset name or a spec object, got {shown(spec)}"
            )
        surface.domain  # noqa: B018 - finds D now (cached on the surface)
    except DesignError:
        raise
    except (ValueError, KeyError, TypeError, LookupError, OSError, ArithmeticError) as exc:
        # ArithmeticError: an overflow in numbers the user chose is their input's fault
        if isinstance(spec, str):
            raise DesignError(str(exc).strip("'\"")) from exc
        raise DesignError(f"invalid surface spec: {exc}") from exc
    return surface


def surface_spec(surface, fallback):
    """The surface's own spec if it offers one, else ``fallback`` (name or spec)."""
    spec = getattr(surface, "spec", None)
    if callable(spec):
        try:
            return spec()
        except (NotImplementedError, ValueError):
            pass
    return fallback


# Per-surface memo of the slow, design-independent queries (rim points found by
# root finding, the symmetry verdict): the optimizer builds thousands of
# designs on one surface. Surfaces are immutable by contract.
_MEMO: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _memo(surface) -> dict:
    try:
        return _MEMO.setdefault(surface, {})
    except TypeError:  # not weak-referenceable: no memo
        return {}


#: rim points memoised per graph surface (a few hundred bytes each)
RIM_MEMO = 20_000


def rim_points(surface, angles) -> np.ndarray:
    """Rim points (m, 2) mm along rays at ``angles`` (rad) from D's centre.

    Memoised per angle on graph surfaces, whose rays are found each on its
    own (the same point whichever angles it is asked with): every caged
    build asks for its layout's ray angles, most of which a drag or the
    optimizer's next design leaves where they were."""
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    if isinstance(surface, GraphSurface) and len(angles) and np.all(np.isfinite(angles)):
        memo = _memo(surface).setdefault("rim_points", {})
        keys = angles.tolist()
        # a snapshot: another thread may clear the memo meanwhile
        known = {a: memo.get(a) for a in set(keys)}
        todo = sorted(a for a, v in known.items() if v is None)
        if todo:
            found = np.asarray(surface.rim_points(np.array(todo)), dtype=float).reshape(-1, 2)
            known.update(zip(todo, found, strict=True))
            if len(memo) + len(todo) > RIM_MEMO:
                memo.clear()
            memo.update(zip(todo, found, strict=True))
        return np.array([known[a] for a in keys], dtype=float).reshape(len(keys), 2)
    many = getattr(surface, "rim_points", None)
    if callable(many):
        return np.asarray(many(angles), dtype=float).reshape(len(angles), 2)
    return np.array([surface.rim_point(float(a)) for a in angles], dtype=float).reshape(-1, 2)


def rim_point(surface, angle: float) -> np.ndarray:
    """``surface.rim_point(angle)`` (mm), memoised per surface."""
    memo = _memo(surface)
    key = ("rim", float(angle))
    if key not in memo:
        memo[key] = np.asarray(surface.rim_point(float(angle)), dtype=float)
    return memo[key]


def symmetry_problem(surface, n: int) -> str | None:
    """Why ``surface`` is not symmetric under rotation by pi/n about the X axis
    through D's centre (None when it is); memoised per surface."""
    memo = _memo(surface)
    key = ("symmetry", int(n))
    if key not in memo:
        memo[key] = _symmetry_problem(surface, int(n))
    return memo[key]


def _symmetry_problem(surface, n: int) -> str | None:
    is_rev = getattr(surface, "is_revolution", None)
    if callable(is_rev) and is_rev():
        return None
    message = (
        f"the central strategy needs a surface symmetric under rotation by pi/{n} about X; "
        "it is not a surface of revolution: design it with the general caged strategy "
        "(Sec. 2.5.2; --strategy caged)"
    )
    center = np.asarray(surface.domain.center, dtype=float)
    angles = np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False) + 0.1234
    rot = math.pi / n
    rim = rim_points(surface, angles) - center
    rim_rot = rim_points(surface, angles + rot) - center
    radius = np.hypot(*rim.T)
    scale = float(radius.max())
    if np.max(np.abs(np.hypot(*rim_rot.T) - radius)) > 1e-7 * scale:
        return message
    frac = np.array([0.1, 0.3, 0.5, 0.7, 0.9])
    rr = (frac[:, None] * radius[None, :]).ravel()
    aa = np.broadcast_to(angles, (len(frac), len(angles))).ravel()
    x0 = surface.lift(center[0] + rr * np.cos(aa), center[1] + rr * np.sin(aa))
    x1 = surface.lift(center[0] + rr * np.cos(aa + rot), center[1] + rr * np.sin(aa + rot))
    x0, x1 = np.asarray(x0, dtype=float), np.asarray(x1, dtype=float)
    if not np.all(np.isfinite(x0) == np.isfinite(x1)):
        return message
    ok = np.isfinite(x0)
    height = float(np.max(np.abs(x0[ok]))) if ok.any() else 1.0
    if np.any(np.abs(x0[ok] - x1[ok]) > 1e-7 * max(height, scale)):
        return message
    return None
