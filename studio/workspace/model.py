"""Plain data the window's parts exchange: drawings and design settings.

Qt-free on purpose: the live-solve process imports it (through
studio.workspace and studio.gui.live) and must start without Qt or VTK.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RibbonDraw:
    """One assembled ribbon as the view draws it."""

    points: np.ndarray  # (N, 3) centroid, mm
    e2: np.ndarray  # (N, 3) in-plane width direction of the section
    width: np.ndarray  # (N,) mm
    u1: np.ndarray  # (N,) out-of-plane displacement, mm (colour)
    #: the sandwich's thin layer: the full width w(S) of eq. 8 at the same nodes
    #: (mm); None for a design without width variables (no thin layer is cut)
    width_full: np.ndarray | None = None


@dataclass(frozen=True)
class WedgeDraw:
    """A bonding wedge drawn as an oriented box."""

    center: np.ndarray  # (3,) mm
    axes: np.ndarray  # (3, 3) rows: length, width, height directions (unit)
    size: tuple[float, float, float]  # mm along those directions


@dataclass(frozen=True)
class DesignSettings:
    """The design-wide settings the dialog edits."""

    E: float = 2500.0  # MPa, polyimide
    nu: float = 0.34
    thickness_rule: str = "ratio"  # "ratio": t = Ls / ratio; "fixed": t = thickness mm
    thickness_ratio: float = 900.0
    thickness: float = 0.05  # mm, used by the "fixed" rule
    n_ribbons: int = 8
    central_fraction: float = 0.1  # a: uniform width over |S - Ls/2| < a Ls
    elements: int = 40  # beam elements per ribbon
    w_C: float = 0.5  # error weights of δ̄ = wC δC + we3 δe3* + we1 δe1*
    w_e3: float = 0.25
    w_e1: float = 0.25
