"""The preset gallery's height maps, computed away from the GUI (Qt-free).

Lifting a parametric preset over a 64 × 64 grid runs a Newton inversion per
point in Python: about half a second each, some 8 s for the whole gallery.
Done on the GUI thread it froze the window (and a drag) in half-second
chunks; done in a thread it would hold the GIL. So the surface panel hands
the presets to one spawned child process of low priority and only turns the
finished ARGB arrays into images. This module imports no Qt, so the child
stays light.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from studio import workspace
from studio.lifeline import die_with_parent

THUMB = 64


def height_map_argb(surface: Any, size: int = THUMB) -> np.ndarray:
    """(size, size) uint32 ARGB of the lift over D: bright = high, 0 (transparent) outside."""
    b = np.asarray(surface.domain.boundary, dtype=float)
    (y0, z0), (y1, z1) = b.min(axis=0), b.max(axis=0)
    half = 0.5 * max(y1 - y0, z1 - z0) * 1.05
    cy, cz = 0.5 * (y0 + y1), 0.5 * (z0 + z1)
    ys = np.linspace(cy - half, cy + half, size)
    zs = np.linspace(cz + half, cz - half, size)  # image rows go down: z up
    Y, Z = np.meshgrid(ys, zs)
    with np.errstate(all="ignore"):
        try:
            X = np.asarray(surface.lift(Y.ravel(), Z.ravel()), dtype=float).reshape(Y.shape)
        except Exception:  # noqa: BLE001 - a surface that cannot lift everywhere: no thumbnail
            X = np.full(Y.shape, np.nan)
    ok = np.isfinite(X)
    if not ok.any():
        return np.zeros((size, size), dtype=np.uint32)
    lo, hi = float(np.nanmin(X)), float(np.nanmax(X))
    t = np.where(ok, (X - lo) / (hi - lo if hi > lo else 1.0), 0.0)
    # a two-colour ramp (dark blue -> yellow), cheap and readable at 72 px
    r = (30 + 225 * t).astype(np.uint32)
    g = (40 + 180 * t).astype(np.uint32)
    bl = (120 - 80 * t).astype(np.uint32)
    return np.ascontiguousarray(
        np.where(ok, (255 << 24) | (r << 16) | (g << 8) | bl, 0).astype(np.uint32)
    )


def preset_thumbnail(name: str, size: int = THUMB) -> tuple[np.ndarray, str]:
    """A preset's height map and description (run in the child process)."""
    return height_map_argb(workspace.preset_surface(name), size), workspace.preset_description(name)


def child_init() -> None:
    """The thumbnail process yields the CPU to the GUI and the live solve,
    and ends with the studio."""
    die_with_parent()
    try:
        os.nice(15)
    except (AttributeError, OSError):  # no nice (Windows): run at normal priority
        pass
