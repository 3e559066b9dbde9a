"""The general caged strategy (Sec. 2.5.2) behind the Strategy seam.

Variables (Box II, reduced by symmetry): for each orbit of sample points
under the design's mirrors, its representative: an end (A or D) by its ray
angle from O (rad), an inner point (B or C) by (y, z) (mm); with widths,
(w1, w2) for each orbit of ribbons. Every other point follows from its
representative by the mirrors, so a symmetric surface keeps a symmetric
framework whatever the optimizer does.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from studio.design.caged import (
    END_SLOTS,
    KEYS,
    SPREAD,
    CagedDesign,
    default_cuts,
    apply_element,
    cuts_of,
    end_angles,
    orbits,
    point_name,
    ribbon_orbits,
)
from studio.design.caged_build import build_caged, check_layout
from studio.design.central import WIDTH_MAX, WIDTH_MIN
from studio.design.errors import DesignError
from studio.design.fields import field, int_field, known_keys, num, thickness
from studio.design.strategy import FrameworkBuild, Handle, VariableSpace, register
from studio.design.surfaces import rim_points
from studio.design.validity import repair_points
from studio.geometry.errors import shown
from studio.geometry.surface import SurfaceError


def _nested(value, path: str, depth: int):
    """A nested list of finite numbers (depth levels), or None."""
    if value is None:
        return None
    if depth == 0:
        from studio.design.fields import number

        return number(value, path)
    if not isinstance(value, list):
        raise DesignError(f"project file: {path} must be a list, got {shown(value)}")
    return [_nested(v, f"{path}[{i}]", depth - 1) for i, v in enumerate(value)]


class CagedStrategy:
    """n ribbons through O, each bounded by its own two cutting lines."""

    name = "caged"

    def default_design(self, surface_source) -> CagedDesign:
        """The straight layout; a preset may set its phi0 ("design" in its file)."""
        over = {}
        if isinstance(surface_source, str):
            from studio.geometry.presets import preset_info

            phi0 = preset_info(surface_source).design.get("phi0")
            if phi0 is not None:
                over["phi0"] = float(phi0)
        return CagedDesign(surface=surface_source, **over)

    def design_from_dict(self, strategy: dict, common: dict) -> CagedDesign:
        known_keys(strategy, KEYS, "strategy")
        sym = strategy.get("symmetry", None)
        if sym is not None and (not isinstance(sym, list)
                                or not all(isinstance(m, str) for m in sym)):
            raise DesignError(f"project file: strategy.symmetry must be a list of mirrors "
                              f"(\"y\", \"z\") or null, got {shown(sym)}")
        return CagedDesign(
            surface=common["surface"],
            n_ribbons=int_field(strategy, "n_ribbons", "strategy.n_ribbons"),
            cuts=_nested(strategy.get("cuts", None), "strategy.cuts", 4),
            phi0=num(strategy, "phi0", "strategy.phi0"),
            central_fraction=num(strategy, "central_fraction", "strategy.central_fraction"),
            thickness=thickness(strategy, "strategy.thickness"),
            widths=_nested(strategy.get("widths", None), "strategy.widths", 2),
            symmetry=None if sym is None else tuple(sym),
            material=common["material"],
            elements=common["elements"],
            release=field(strategy, "release", str, "strategy.release")
            if "release" in strategy else "radial",
        )

    def check(self, design: CagedDesign, surface) -> list[str]:
        try:
            return check_layout(design, surface)[0]
        except (DesignError, SurfaceError) as exc:
            return [str(exc)]

    def build(self, design: CagedDesign, surface) -> FrameworkBuild:
        return build_caged(design, surface)

    # ----------------------------------------------------------- handles
    def handles(self, design: CagedDesign, surface) -> list[Handle]:
        cuts = cuts_of(design, surface).reshape(-1, 2)
        obs, _ = orbits(design, surface)
        rep = {}
        for o in obs:
            names = tuple(point_name(k) for k, _ in o.members)
            for k, _ in o.members:
                rep[k] = (k == o.representative, tuple(n for n in names if n != point_name(k)))
        out = [Handle("O", tuple(np.asarray(surface.domain.center, float)), "inner", -1,
                      free=False)]
        for j in range(len(cuts)):
            free, partners = rep[j]
            out.append(Handle(point_name(j), (float(cuts[j, 0]), float(cuts[j, 1])),
                              "end" if j % 4 in END_SLOTS else "inner", j // 8,
                              partners=partners, free=True))
        return out

    def move_handle(self, design: CagedDesign, surface, name: str, yz) -> CagedDesign:
        obs, _ = orbits(design, surface)
        names = {point_name(j): j for j in range(design.n_ribbons * 8)}
        if name not in names:
            raise DesignError(f"the caged strategy has no movable sample point {name!r}")
        j = names[name]
        c = np.asarray(surface.domain.center, dtype=float)
        cuts = cuts_of(design, surface).reshape(-1, 2)
        orbit = next(o for o in obs if any(k == j for k, _ in o.members))
        g_j = dict(orbit.members)[j]
        p = np.asarray(yz, dtype=float)
        # the representative's value from the moved point (mirrors are involutions)
        if orbit.slot in END_SLOTS:
            value = apply_element(g_j, math.atan2(p[1] - c[1], p[0] - c[0]), orbit.slot, c)
        else:
            value = apply_element(g_j, p, orbit.slot, c)
        cuts = _set_orbit(cuts, orbit, value, c, surface)
        return dataclasses.replace(design, cuts=cuts.reshape(design.n_ribbons, 2, 4, 2))

    # --------------------------------------------------------- variables
    def variables(self, design: CagedDesign, surface, widths: bool) -> VariableSpace:
        obs, _ = orbits(design, surface)
        c = np.asarray(surface.domain.center, dtype=float)
        boundary = np.asarray(surface.domain.boundary, dtype=float)
        cuts = cuts_of(design, surface)
        ang = end_angles(cuts, c)
        flat = cuts.reshape(-1, 2)
        sector = math.pi / (2 * design.n_ribbons)
        rim = np.hypot(*(boundary - c).T)
        # windows about the straight layout: a random design in them is most
        # often a valid layout (lines crossing are refused, not solved)
        end_window = 0.5 * sector
        inner_window = 0.15 * float(rim.max())
        names, lo, hi, start = [], [], [], []
        for o in obs:
            j = o.representative
            nm = point_name(j)
            if o.slot in END_SLOTS:
                r, line = j // 8, (j // 4) % 2
                a0 = _default_angle(design, r, line, o.slot)
                a = a0 + float(np.mod(ang[r, line, 0 if o.slot == 0 else 1] - a0 + math.pi,
                                      2 * math.pi) - math.pi)
                names.append(f"{nm}.angle")
                lo.append(a0 - end_window)
                hi.append(a0 + end_window)
                start.append(a)
            else:
                d0 = _default_point(design, surface, j)
                names += [f"{nm}.y", f"{nm}.z"]
                lo += [max(d0[0] - inner_window, boundary[:, 0].min()),
                       max(d0[1] - inner_window, boundary[:, 1].min())]
                hi += [min(d0[0] + inner_window, boundary[:, 0].max()),
                       min(d0[1] + inner_window, boundary[:, 1].max())]
                start += [flat[j, 0], flat[j, 1]]
        if widths:
            for group in ribbon_orbits(obs, design.n_ribbons):
                r = group[0]
                names += [f"R{r + 1}.w1", f"R{r + 1}.w2"]
                lo += [WIDTH_MIN, WIDTH_MIN]
                hi += [WIDTH_MAX, WIDTH_MAX]
                start += list(design.widths[r]) if design.widths is not None else [1.0, 1.0]
        lo, hi = np.array(lo, float), np.array(hi, float)
        return VariableSpace(tuple(names), lo, hi, np.clip(np.array(start, float), lo, hi))

    def repair(self, design, surface, space: VariableSpace, x: np.ndarray) -> np.ndarray:
        """Clip to the box, then pull the inner sample points into D (2 % margin)."""
        x = np.clip(np.asarray(x, dtype=float), space.lower, space.upper)
        ys = [k for k, n in enumerate(space.names) if n.endswith(".y")]
        if ys:
            pts = np.array([[x[k], x[k + 1]] for k in ys])
            fixed = np.asarray(repair_points(pts, surface), dtype=float)
            for row, k in enumerate(ys):
                x[k], x[k + 1] = fixed[row]
        return x

    def design_at(self, design: CagedDesign, surface, space: VariableSpace,
                  x: np.ndarray) -> CagedDesign:
        x = np.asarray(x, dtype=float)
        obs, _ = orbits(design, surface)
        c = np.asarray(surface.domain.center, dtype=float)
        cuts = cuts_of(design, surface).reshape(-1, 2).copy()
        k = 0
        for o in obs:
            if o.slot in END_SLOTS:
                value, k = float(x[k]), k + 1
            else:
                value, k = x[k:k + 2].copy(), k + 2
            cuts = _set_orbit(cuts, o, value, c, surface, snap=False)
        cuts = _snap(cuts.reshape(design.n_ribbons, 2, 4, 2), surface)
        over: dict = {"cuts": cuts}
        if k < len(x):
            w = np.ones((design.n_ribbons, 2)) if design.widths is None else np.array(
                design.widths, dtype=float)
            for group in ribbon_orbits(obs, design.n_ribbons):
                w[group] = x[k:k + 2]
                k += 2
            over["widths"] = w
        return dataclasses.replace(design, **over)

    def describe(self, space: VariableSpace, x: np.ndarray) -> dict:
        return {"variables": {n: float(v) for n, v in zip(space.names, np.asarray(x, float),
                                                          strict=True)}}


def _default_angle(design: CagedDesign, r: int, line: int, slot: int) -> float:
    phi = design.phi0 + r * math.pi / design.n_ribbons
    d = (1.0 if line == 0 else -1.0) * SPREAD * math.pi / (2 * design.n_ribbons)
    return phi + (math.pi if slot == 0 else 0.0) + d


def _default_point(design: CagedDesign, surface, j: int) -> np.ndarray:
    """Sample point j (flat index) of the straight default layout (mm)."""
    return default_cuts(design, surface).reshape(-1, 2)[j]


def _set_orbit(flat: np.ndarray, orbit, value, c, surface, snap: bool = True) -> np.ndarray:
    """Every member of ``orbit`` set from the representative's ``value`` (an
    end's ray angle, or an inner point's (y, z))."""
    out = np.array(flat, dtype=float)
    for k, g in orbit.members:
        v = apply_element(g, value, orbit.slot, c)
        if orbit.slot in END_SLOTS:
            # an end is stored as a point on its ray (snapped onto D's boundary later)
            rim = rim_points(surface, [v])[0] if snap else c + np.array([math.cos(v),
                                                                        math.sin(v)])
            out[k] = rim
        else:
            out[k] = v
    return out


def _snap(cuts: np.ndarray, surface) -> np.ndarray:
    from studio.design.caged import snap_ends

    return snap_ends(cuts, surface)


CAGED = register(CagedStrategy())
