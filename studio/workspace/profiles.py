"""Width profiles (issue 12) as the studio edits them: k control values of
w-bar from the joint to the end, the closed-form moment profile, and the cut
widths the layout's bar shows."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from studio.workspace.documents import design_of, strategy_name, surface_of, with_design
from studio.workspace.errors import DesignProblem, design_error
from studio.workspace.model import RibbonDraw


def takes_width_profile(doc: Any) -> bool:
    """Whether the document's strategy has a width profile (the central one)."""
    return hasattr(design_of(doc), "width_profile")


def width_profile_of(doc: Any) -> tuple[float, ...] | None:
    """The document's width profile (w-bar at the k controls, joint first), or None."""
    return getattr(design_of(doc), "width_profile", None)


def min_width_of(doc: Any) -> float | None:
    """The smallest width the laser cuts (mm), None for a strategy without one."""
    v = getattr(design_of(doc), "min_width", None)
    return None if v is None else float(v)


def _profile_start(design: Any, k: int) -> np.ndarray:
    """The profile a first edit starts from: the design's own, else its two width
    variables (w1, w2) sampled at the k controls, else uniform (w-bar = 1)."""
    from studio.design.width import normalised_width, profile_positions, profile_width

    u = profile_positions(k)
    if design.width_profile is not None:
        current = np.asarray(design.width_profile, dtype=float)
        if len(current) == k:
            return current
        # another k: the same curve, resampled (Ls = 2, S = 1 + u)
        return np.asarray(profile_width(1.0 + u, 2.0, current), dtype=float)
    if design.widths is not None:
        return np.asarray(normalised_width(1.0 + u, 2.0, design.widths), dtype=float)
    return np.ones(k)


def with_width_profile(doc: Any, values: Any) -> Any:
    """The document with the width profile ``values`` (w-bar, joint first; None:
    uniform). A profile replaces the two width variables (they are exclusive)."""
    design = design_of(doc)
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    profile = None if values is None else tuple(float(v) for v in values)
    try:
        new = dataclasses.replace(design, width_profile=profile,
                                  widths=None if profile is not None else design.widths)
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return with_design(doc, new)


def with_profile_control(doc: Any, control: int, value: float, k: int) -> Any:
    """The document with width control ``control`` (0: the joint .. k - 1: the
    end) set to w-bar ``value``; a design without a k-point profile starts from
    what its width is now (see _profile_start)."""
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    values = _profile_start(design_of(doc), int(k))
    if not 0 <= control < len(values):
        raise DesignProblem(f"width_profile has no control {control} (k = {len(values)})")
    values[control] = float(value)
    return with_width_profile(doc, values)


def with_profile_controls(doc: Any, k: int) -> Any:
    """The document's width profile resampled at ``k`` controls (PCHIP, so the
    curve is the same where it can be); a uniform design stays uniform."""
    design = design_of(doc)
    if not takes_width_profile(doc) or design.width_profile is None:
        return doc
    return with_width_profile(doc, _profile_start(design, int(k)))


def moment_profile_document(doc: Any, k: int) -> Any:
    """The document with the closed-form width profile of k controls
    (studio.design.profile.moment_profile: EI kappa = M0 - P X on its target
    meridian); DesignProblem when the closed form does not hold (a ribbon not
    in one vertical plane) or finds no profile."""
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    from studio.design.profile import moment_profile

    try:
        values = moment_profile(design_of(doc), surface_of(doc), int(k))
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return with_width_profile(doc, values)


def cut_widths(ribbons: list[RibbonDraw]) -> tuple[float | None, list[float], float]:
    """(narrowest cut width, each bonded end's width, the narrowest end a wedge
    holds), mm, of assembled ribbons as drawn (None, [] without ribbons); the
    wedge's limit is the design package's (studio.design.profile)."""
    from studio.design.profile import WEDGE_MIN_WIDTH

    widths = [np.asarray(r.width, dtype=float) for r in ribbons if len(r.width)]
    if not widths:
        return None, [], WEDGE_MIN_WIDTH
    ends = [float(w[i]) for w in widths for i in (0, -1)]
    return float(min(w.min() for w in widths)), ends, WEDGE_MIN_WIDTH
