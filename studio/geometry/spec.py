"""Surfaces as plain JSON-serialisable dicts: ``surface.spec()`` and back.

A spec is ``{"kind": ..., ...}`` with the constructor arguments of that kind:

- ``implicit``: F, side, scale, optional region, center, extent, height, name
- ``explicit``: f, y_range, z_range, scale, optional clip_to_platform, region, center, name
- ``parametric``: x, y, z, alpha_range, beta_range, scale, optional parameters, center, name,
  plane (the assembly plane x = plane: trimmed to x >= plane and lowered onto x = 0)
- ``revolution``: control_points, scale, optional name

Numbers in ranges may be constant text ("-pi/3"). Unknown kinds or keys, and
missing keys, raise SurfaceError naming them.
"""

from __future__ import annotations

from studio.geometry.errors import shown
from studio.geometry.explicit import ExplicitSurface
from studio.geometry.implicit import ImplicitSurface
from studio.geometry.parametric import ParametricSurface
from studio.geometry.revolution import RevolutionSurface
from studio.geometry.surface import Surface, SurfaceError

#: kind -> (class, required keys, optional keys, {spec key: constructor argument})
KINDS = {
    "implicit": (
        ImplicitSurface,
        ("F",),
        ("side", "scale", "region", "center", "extent", "height", "name"),
        {"F": "F_text"},
    ),
    "explicit": (
        ExplicitSurface,
        ("f", "y_range", "z_range"),
        ("scale", "clip_to_platform", "region", "center", "extent", "name"),
        {"f": "f_text"},
    ),
    "parametric": (
        ParametricSurface,
        ("x", "y", "z", "alpha_range", "beta_range"),
        ("scale", "parameters", "center", "name", "plane"),
        {"x": "x_text", "y": "y_text", "z": "z_text"},
    ),
    "revolution": (
        RevolutionSurface,
        ("control_points",),
        ("scale", "name"),
        {},
    ),
}


def surface_from_spec(spec: dict) -> Surface:
    """Build the surface a spec describes (see the module docstring)."""
    if not isinstance(spec, dict):
        raise SurfaceError(f"a surface spec must be a JSON object, got {type(spec).__name__}")
    kind = spec.get("kind")
    if kind not in KINDS:
        raise SurfaceError(
            f"unknown surface kind {shown(kind)} (known: {', '.join(KINDS)})"
            if kind is not None
            else f"a surface spec needs a 'kind' ({', '.join(KINDS)})"
        )
    cls, required, optional, rename = KINDS[kind]
    missing = [k for k in required if k not in spec]
    if missing:
        raise SurfaceError(f"{kind} surface spec is missing {', '.join(repr(k) for k in missing)}")
    unknown = sorted(set(spec) - set(required) - set(optional) - {"kind"})
    if unknown:
        allowed = ", ".join(required + optional)
        names = ", ".join(shown(k, 30) for k in unknown[:5])
        if len(unknown) > 5:
            names += f", ... ({len(unknown)} in all)"
        raise SurfaceError(
            f"unknown key(s) {names} in {kind} surface spec (allowed: {allowed})"
        )
    kwargs = {rename.get(k, k): v for k, v in spec.items() if k != "kind"}
    return cls(**kwargs)
