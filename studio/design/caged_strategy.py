"""The general caged strategy (Sec. 2.5.2) behind the Strategy seam.

Variables (Box II, reduced by symmetry): for each orbit of sample points
under the design's mirrors, its representative: an end (A or D) by its ray's
place in its half sector, an inner point (B or C) by that and its distance
from O (see ``CagedStrategy.variables``); with widths, (w1, w2) for each
orbit of ribbons. Every other point follows from its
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
    CagedDesign,
    apply_element,
    cuts_of,
    orbits,
    point_name,
    ribbon_orbits,
    snap_ends,
)
from studio.design.caged_build import build_caged, check_layout
from studio.design.central import WIDTH_MAX, WIDTH_MIN
from studio.design.errors import DesignError
from studio.design.fields import field, int_field, known_keys, num, thickness
from studio.design.strategy import FrameworkBuild, Handle, VariableSpace, register
from studio.design.surfaces import rim_points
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
            wedge=field(strategy, "wedge", str, "strategy.wedge")
            if "wedge" in strategy else "incline",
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
        """Sector coordinates of each orbit's representative point.

        Each cutting line keeps to its own half of its ribbon's sector (the
        sectors of angle pi/n tile D about O): ``s`` in [0.3, 0.95] is how far
        from the ribbon's axis towards the sector's edge the point's ray lies
        (the default layout is s = 0.9), ``r`` in [0.3, 0.7] is an inner
        point's distance from O as a fraction of the boundary's along that
        ray. Every point of this box is then a layout whose ribbons cannot
        overlap and whose two lines cannot cross at their sample points, so
        the optimizer spends its budget on designs, not on refusals; the
        price is that a ribbon's centroid keeps within half a sector of its
        axis.
        """
        obs, _ = orbits(design, surface)
        c = np.asarray(surface.domain.center, dtype=float)
        cuts = cuts_of(design, surface).reshape(-1, 2)
        names, lo, hi, start = [], [], [], []
        for o in obs:
            j = o.representative
            nm = point_name(j)
            s, r = _sector_coordinates(design, surface, j, cuts[j], c)
            names.append(f"{nm}.s")
            lo.append(S_RANGE[0])
            hi.append(S_RANGE[1])
            start.append(s)
            if o.slot not in END_SLOTS:
                names.append(f"{nm}.r")
                lo.append(R_RANGE[0])
                hi.append(R_RANGE[1])
                start.append(r)
        if widths:
            for group in ribbon_orbits(obs, design.n_ribbons):
                r = group[0]
                names += [f"R{r + 1}.w1", f"R{r + 1}.w2"]
                lo += [WIDTH_MIN, WIDTH_MIN]
                hi += [WIDTH_MAX, WIDTH_MAX]
                start += list(design.widths[r]) if design.widths is not None else [1.0, 1.0]
        lo, hi = np.array(lo, float), np.array(hi, float)
        return VariableSpace(tuple(names), lo, hi, np.clip(np.array(start, float), lo, hi))

    def repair(self, design, surface, space: VariableSpace, x: np.ndarray) -> np.ndarray:  # noqa: ARG002 - the Strategy protocol
        """Clip to the box: every point of it is a layout (see ``variables``)."""
        return np.clip(np.asarray(x, dtype=float), space.lower, space.upper)

    def design_at(self, design: CagedDesign, surface, space: VariableSpace,  # noqa: ARG002 - the Strategy protocol
                  x: np.ndarray) -> CagedDesign:
        x = np.asarray(x, dtype=float)
        obs, _ = orbits(design, surface)
        c = np.asarray(surface.domain.center, dtype=float)
        cuts = cuts_of(design, surface).reshape(-1, 2).copy()
        # one boundary query for every ray (each query is a root search)
        k, plan = 0, []
        for o in obs:
            theta = _sector_angle(design, o.representative, float(x[k]))
            k += 1
            r = None
            if o.slot not in END_SLOTS:
                r, k = float(x[k]), k + 1
            plan.append((o, theta, r))
        inner = [t for _, t, r in plan if r is not None]
        rims = iter(rim_points(surface, inner) if inner else ())
        for o, theta, r in plan:
            value = theta if r is None else c + r * (next(rims) - c)
            cuts = _set_orbit(cuts, o, value, c, surface, snap=False)
        cuts = snap_ends(cuts.reshape(design.n_ribbons, 2, 4, 2), surface).reshape(-1, 2)
        over: dict = {"cuts": cuts.reshape(design.n_ribbons, 2, 4, 2)}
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


#: range of a sample point's sector coordinate s and of an inner point's r
S_RANGE = (0.3, 0.95)
R_RANGE = (0.3, 0.7)


def _arm(design: CagedDesign, j: int) -> tuple[float, float]:
    """Axis angle (rad) of the arm that sample point j (flat index) shapes,
    and the sign of its line's side: line 1 at +, line 2 at - (as laid out)."""
    r, line, slot = j // 8, (j // 4) % 2, j % 4
    axis = design.phi0 + r * math.pi / design.n_ribbons + (math.pi if slot in (0, 1) else 0.0)
    return axis, (1.0 if line == 0 else -1.0)


def _sector_angle(design: CagedDesign, j: int, s: float) -> float:
    """Ray angle (rad) of sample point j at sector coordinate s."""
    axis, sign = _arm(design, j)
    return axis + sign * s * math.pi / (2 * design.n_ribbons)


def _sector_coordinates(design: CagedDesign, surface, j: int, p, c) -> tuple[float, float]:
    """(s, r) of sample point j at p (mm): see CagedStrategy.variables."""
    axis, sign = _arm(design, j)
    d = np.asarray(p, dtype=float) - c
    theta = math.atan2(d[1], d[0])
    off = math.remainder(theta - axis, 2 * math.pi)
    s = sign * off / (math.pi / (2 * design.n_ribbons))
    rim = rim_points(surface, [theta])[0] - c
    r = float(np.hypot(*d) / max(np.hypot(*rim), 1e-300))
    return float(s), r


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


CAGED = register(CagedStrategy())
