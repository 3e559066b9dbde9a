"""The design output document (``studio design --json``): stable keys, plain
lists of floats, described in docs/design-json.md."""

from __future__ import annotations

import math

import numpy as np

from studio.design.document import DesignDocument
from studio.design.ribbons import DesignBuild, Ribbon
from studio.design.strategy import strategy_of
from studio.design.surfaces import resolve_surface, surface_spec

DESIGN_FORMAT = "buckle-studio-design"
DESIGN_VERSION = 1
UNITS = {"length": "mm", "force": "N", "stress": "MPa", "angle": "rad"}


def _list(a) -> list:
    """Nested lists of floats; NaN (an undefined Frenet normal) becomes null."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        v = float(arr)
        return None if math.isnan(v) else v
    out = arr.tolist()
    if np.isnan(arr).any():
        return _nan_to_none(out)
    return out


def _nan_to_none(x):
    if isinstance(x, list):
        return [_nan_to_none(v) for v in x]
    return None if isinstance(x, float) and math.isnan(x) else x


def ribbon_dict(r: Ribbon) -> dict:
    """One ribbon of the output document."""
    t, p = r.target, r.precursor
    return {
        "index": r.index,
        "angle": r.angle,
        "length": t.Ls,
        "thickness": p.thickness,
        "S": _list(t.S),
        "target": {
            "points": _list(t.points),
            "e1": _list(t.e1),
            "e2": _list(t.e2),
            "e3": _list(t.e3),
            "e1_star": _list(t.e1_star),
            "theta": _list(t.theta),
            "kappa1": _list(t.kappa1),
            "kappa1_star": _list(t.kappa1_star),
            "kappa2": _list(t.kappa2),
        },
        "width": _list(p.width),
        "width_full": _list(t.width),
        "precursor": {
            "points": _list(p.points),
            "E1": _list(p.E1),
            "E2": _list(p.E2),
            "E3": _list(p.E3),
            "beta": p.beta,
            "outline": {"left": _list(p.outline_left), "right": _list(p.outline_right)},
        },
        "ends": [
            {
                "name": e.name,
                "node": e.node,
                "S": e.S,
                "target_point": _list(e.target_point),
                "precursor_point": _list(e.precursor_point),
                "displacement": _list(e.displacement),
                "rotation": _list(e.rotation),
                "axis": _list(e.axis),
                "incline": e.incline,
                "twist": e.twist,
            }
            for e in r.ends
        ],
    }


def build_document(doc: DesignDocument, surface=None) -> DesignBuild:
    """Build the document's design through its strategy (surface resolved from
    it when None)."""
    if surface is None:
        surface = resolve_surface(doc.design.surface)
    return strategy_of(doc.design).build(doc.design, surface)


def design_document(doc: DesignDocument, surface=None, build: DesignBuild | None = None) -> dict:
    """The output document of a design: surface, strategy, material and every
    ribbon's target, precursor and end loads (mm, N, MPa, rad)."""
    d = doc.design
    if surface is None:
        surface = resolve_surface(d.surface)
    if build is None:
        build = strategy_of(d).build(d, surface)
    return {
        "format": DESIGN_FORMAT,
        "version": DESIGN_VERSION,
        "units": dict(UNITS),
        "surface": surface_spec(surface, d.surface),
        "strategy": d.variables(),
        "material": {"E": d.material.E, "nu": d.material.nu},
        "mesh": {"elements": d.elements},
        "weights": dict(doc.weights),
        "center": [0.0, *map(float, build.center)],
        "beta": float(build.beta),
        "joints": [
            {"name": j.name, "members": [{"ribbon": int(r), "node": int(i)} for r, i in j.members]}
            for j in build.joints
        ],
        "ribbons": [ribbon_dict(r) for r in build.ribbons],
    }
