"""Surfaces as the design package sees them: resolved from a preset name or a
spec, and checked for the rotational symmetry the central strategy needs."""

from __future__ import annotations

import importlib
import math

import numpy as np

from studio.design.errors import DesignError


def resolve_surface(spec):
    """A Surface from a preset name (str) or a surface spec (dict)."""
    try:
        presets = importlib.import_module("studio.geometry.presets")
    except ModuleNotFoundError as exc:
        raise DesignError("surface presets are not available (studio.geometry.presets)") from exc
    try:
        if isinstance(spec, str):
            return presets.load_preset(spec)
        if isinstance(spec, dict):
            return presets.surface_from_spec(spec)
    except DesignError:
        raise
    except (ValueError, KeyError, TypeError, FileNotFoundError) as exc:
        what = f"preset {spec!r}" if isinstance(spec, str) else "surface spec"
        raise DesignError(f"unknown or invalid {what}: {exc}") from exc
    raise DesignError(f"surface must be a preset name or a spec object, got {spec!r}")


def surface_spec(surface, fallback):
    """The surface's own spec if it offers one, else ``fallback`` (name or spec)."""
    spec = getattr(surface, "spec", None)
    if callable(spec):
        try:
            return spec()
        except (NotImplementedError, ValueError):
            pass
    return fallback


def symmetry_problem(surface, n: int) -> str | None:
    """Why ``surface`` is not symmetric under rotation by pi/n about the X axis
    through D's centre (None when it is). Samples lift on circles and the rim."""
    is_rev = getattr(surface, "is_revolution", None)
    if callable(is_rev) and is_rev():
        return None
    message = (
        f"the central strategy needs a surface symmetric under rotation by pi/{n} about X; "
        "use the general caged strategy"
    )
    center = np.asarray(surface.domain.center, dtype=float)
    angles = np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False) + 0.1234
    rot = math.pi / n
    rim = np.array([surface.rim_point(a) for a in angles]) - center
    rim_rot = np.array([surface.rim_point(a + rot) for a in angles]) - center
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
