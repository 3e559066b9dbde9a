"""The central strategy (Sec. 2.1) behind the Strategy seam.

Its design is ``CentralDesign``; its build is n rotations of ribbon 0, which
alone is solved (the shortcut the n-fold symmetry allows). The designer moves
the sample points A1..Ak of the L half; -Ak..-A1 are their reflections
through O and move with them. The optimization variables are A = (y_A, z_A)
(one sample point, paper eq. 12) and optionally the widths (w1, w2) (eq. 17),
or, for a design with a width profile, its k control values b0..b(k-1).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from studio.design.central import (
    DEFAULT_MIN_WIDTH,
    PROFILE_CONTROLS,
    WIDTH_MAX,
    WIDTH_MIN,
    CentralDesign,
    half_points,
    sample_sequence,
)
from studio.design.errors import DesignError
from studio.design.fields import (
    field,
    int_field,
    known_keys,
    num,
    number,
    points,
    thickness,
    widths,
)
from studio.design.ribbons import build_central, check_design
from studio.design.strategy import FrameworkBuild, Handle, VariableSpace, register
from studio.design.validity import repair_points
from studio.geometry.errors import shown

#: the lowest control value of a width profile the optimizer tries (the cut
#: width is clipped at min_width anyway; w-bar must stay > 0)
PROFILE_LOWER = 0.01

#: the keys of a central "strategy" object in a project file
KEYS = ("name", "n_ribbons", "points", "phi0", "central_fraction", "thickness", "widths",
        "release", "width_profile", "min_width")


def _names(k: int) -> list[str]:
    return [f"A{i + 1}" if k > 1 else "A" for i in range(k)]


class CentralStrategy:
    """n identical ribbons through O (paper Sec. 2.1)."""

    name = "central"

    def default_design(self, surface_source) -> CentralDesign:
        return CentralDesign(surface=surface_source)

    def design_from_dict(self, strategy: dict, common: dict) -> CentralDesign:
        known_keys(strategy, KEYS, "strategy")
        return CentralDesign(
            surface=common["surface"],
            n_ribbons=int_field(strategy, "n_ribbons", "strategy.n_ribbons"),
            points=points(strategy.get("points", None), "strategy.points"),
            phi0=num(strategy, "phi0", "strategy.phi0"),
            central_fraction=num(strategy, "central_fraction", "strategy.central_fraction"),
            thickness=thickness(strategy, "strategy.thickness"),
            widths=widths(strategy.get("widths", None), "strategy.widths"),
            material=common["material"],
            elements=common["elements"],
            release=_release(strategy),
            width_profile=_profile(strategy.get("width_profile", None), "strategy.width_profile"),
            min_width=num(strategy, "min_width", "strategy.min_width")
            if "min_width" in strategy else DEFAULT_MIN_WIDTH,
        )

    def check(self, design: CentralDesign, surface) -> list[str]:
        return check_design(design, surface)

    def build(self, design: CentralDesign, surface) -> FrameworkBuild:
        return build_central(design, surface)

    def handles(self, design: CentralDesign, surface) -> list[Handle]:
        seq = sample_sequence(design, surface)
        k = len(half_points(design, surface))
        names = _names(k)
        out = [Handle("L", tuple(seq[0]), "end", 0, free=False)]
        for i, n in enumerate(names):
            out.append(Handle(n, tuple(seq[1 + i]), "inner", 0, partners=(f"-{n}",)))
        out.append(Handle("O", tuple(seq[k + 1]), "inner", -1, free=False))
        for i, n in enumerate(reversed(names)):
            out.append(Handle(f"-{n}", tuple(seq[k + 2 + i]), "inner", 0, partners=(n,),
                              free=True))
        out.append(Handle("R", tuple(seq[-1]), "end", 0, free=False))
        return out

    def move_handle(self, design: CentralDesign, surface, name: str, yz) -> CentralDesign:
        pts = [tuple(p) for p in half_points(design, surface)]
        names = _names(len(pts))
        y, z = (float(v) for v in yz)
        if name in names:
            pts[names.index(name)] = (y, z)
        elif name.startswith("-") and name[1:] in names:
            c = np.asarray(surface.domain.center, dtype=float)
            pts[names.index(name[1:])] = (2.0 * c[0] - y, 2.0 * c[1] - z)  # B = -A
        else:
            raise DesignError(f"the central strategy has no movable sample point {name!r}")
        return dataclasses.replace(design, points=tuple(pts))

    def variables(self, design: CentralDesign, surface, widths: bool) -> VariableSpace:
        boundary = np.asarray(surface.domain.boundary, dtype=float)
        c = np.asarray(surface.domain.center, dtype=float)
        # A and -A give different ribbons; the mirror y -> -y of a surface of
        # revolution maps a ribbon onto its mirror image with the same errors,
        # so the half disc y_A >= y_O holds every distinct design
        names = ["y_A", "z_A"]
        lower = [c[0], boundary[:, 1].min()]
        upper = [boundary[:, 0].max(), boundary[:, 1].max()]
        start = list(half_points(design, surface)[0])
        if widths and design.width_profile is not None:
            # a design with a width profile optimises its k controls (joint .. end)
            k = len(design.width_profile)
            names += [f"b{j}" for j in range(k)]
            lower += [PROFILE_LOWER] * k
            upper += [WIDTH_MAX] * k
            start += list(design.width_profile)
        elif widths:
            names += ["w1", "w2"]
            lower += [WIDTH_MIN, WIDTH_MIN]
            upper += [WIDTH_MAX, WIDTH_MAX]
            start += list(design.widths or (1.0, 1.0))
        return VariableSpace(tuple(names), np.array(lower, float), np.array(upper, float),
                             np.clip(np.array(start, float), lower, upper))

    def repair(self, design, surface, space: VariableSpace, x: np.ndarray) -> np.ndarray:  # noqa: ARG002 - the Strategy protocol
        """Clip to the box, then pull the sample point into D (2 % margin)."""
        x = np.clip(np.asarray(x, dtype=float), space.lower, space.upper)
        (y, z), = repair_points([x[:2]], surface)
        out = x.copy()
        out[:2] = (y, z)
        return out

    def design_at(self, design: CentralDesign, surface, space: VariableSpace,  # noqa: ARG002 - the Strategy protocol
                  x: np.ndarray) -> CentralDesign:
        x = np.asarray(x, dtype=float)
        over = {"points": ((float(x[0]), float(x[1])),)}
        if "w1" in space.names:
            over["widths"] = (float(x[2]), float(x[3]))
        if "b0" in space.names:
            over["width_profile"] = tuple(float(v) for v in x[2:])
        return dataclasses.replace(design, **over)

    def describe(self, space: VariableSpace, x: np.ndarray) -> dict:
        x = np.asarray(x, dtype=float)
        out = {"points": [[float(x[0]), float(x[1])]]}
        if "w1" in space.names:
            out["widths"] = [float(x[2]), float(x[3])]
        if "b0" in space.names:
            out["width_profile"] = [float(v) for v in x[2:]]
        return out


def _profile(value, path: str):
    """[w-bar_0, ..., w-bar_k-1] (joint to end) as a tuple of floats, or None."""
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise DesignError(
            f"project file: {path} must be a list of control values or null, got {shown(value)}"
        )
    lo, hi = PROFILE_CONTROLS
    if not lo <= len(value) <= hi:
        raise DesignError(
            f"project file: {path} must have {lo}..{hi} control values, got {len(value)}"
        )
    return tuple(number(v, f"{path}[{i}]") for i, v in enumerate(value))


def _release(strategy: dict) -> str:
    if "release" not in strategy:
        return "radial"
    return field(strategy, "release", str, "strategy.release")


CENTRAL = register(CentralStrategy())
