"""The sliced strategy (Sec. 3) behind the Strategy seam.

Variables, reduced by symmetry: for each orbit of sample points under the
design's mirrors, its representative's strip coordinate ``s`` and, for an
inner point (B, M, C), its chord coordinate ``r`` (studio.design.sliced);
a middle point on an "along" mirror keeps r = 0.5. With widths, (w1, w2)
for each orbit of ribbons (the slices, then the connector). Every other
point follows by the mirrors, so a symmetric surface keeps a symmetric
framework whatever the optimizer does.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from studio.design.central import WIDTH_MAX, WIDTH_MIN
from studio.design.errors import DesignError
from studio.design.fields import field, int_field, known_keys, num, number, thickness
from studio.design.sliced import (
    END_SLOTS,
    KEYS,
    MID_SLOT,
    R_DEFAULT,
    SEAM_GAP,
    SlicedDesign,
    coordinates,
    cuts_of,
    mirror_sr,
    orbits,
    point_name,
    points_at,
    ribbon_orbits,
    slicing,
)
from studio.design.sliced_build import build_sliced, check_layout
from studio.design.strategy import FrameworkBuild, Handle, VariableSpace, register
from studio.geometry.errors import shown
from studio.geometry.surface import SurfaceError

#: range of a sample point's strip coordinate s (the default layout: 0.9)
S_RANGE = (0.7, 0.95)
#: range of an inner point's chord coordinate r, per slot (B, M, C): each
#: keeps to its own part of the chord, so the points stay in order
R_RANGES = {1: (0.18, 0.34), 2: (0.46, 0.54), 3: (0.66, 0.82)}


def _nested(value, path: str, depth: int):
    """A nested list of finite numbers (depth levels), or None."""
    if value is None:
        return None
    if depth == 0:
        return number(value, path)
    if not isinstance(value, list):
        raise DesignError(f"project file: {path} must be a list, got {shown(value)}")
    return [_nested(v, f"{path}[{i}]", depth - 1) for i, v in enumerate(value)]


def _apply(g: tuple[str, ...], s: float, r: float) -> tuple[float, float]:
    for m in g:
        s, r = mirror_sr(s, r, m)
    return s, r


def _ribbon_name(design: SlicedDesign, r: int) -> str:
    return "C" if r == design.n_slices else f"S{r + 1}"


class SlicedStrategy:
    """Parallel slices ending on the plane x = 0 and one connector through
    their middles (paper Sec. 3, Fig. 5(a))."""

    name = "sliced"

    def default_design(self, surface_source) -> SlicedDesign:
        """The straight layout; a preset may set n_slices and direction ("design")."""
        over = {}
        if isinstance(surface_source, str):
            from studio.geometry.presets import preset_info

            info = preset_info(surface_source).design
            if info.get("n_slices") is not None:
                over["n_slices"] = int(info["n_slices"])
            if info.get("direction") is not None:
                over["direction"] = float(info["direction"])
            # eq. 29's rings need their ends turned in-plane (docs/strategies.md)
            for key in ("wedge", "family"):
                if info.get(key) is not None:
                    over[key] = str(info[key])
            if info.get("seam_gap") is not None:
                over["seam_gap"] = float(info["seam_gap"])
        return SlicedDesign(surface=surface_source, **over)

    def design_from_dict(self, strategy: dict, common: dict) -> SlicedDesign:
        known_keys(strategy, KEYS, "strategy")
        sym = strategy.get("symmetry", None)
        if sym is not None and (not isinstance(sym, list)
                                or not all(isinstance(m, str) for m in sym)):
            raise DesignError("project file: strategy.symmetry must be a list of mirrors "
                              f"(\"along\", \"across\") or null, got {shown(sym)}")
        direction = strategy.get("direction", None)
        cw = strategy.get("connector_width", None)
        return SlicedDesign(
            surface=common["surface"],
            n_slices=int_field(strategy, "n_slices", "strategy.n_slices"),
            direction=None if direction is None else number(direction, "strategy.direction"),
            cuts=_nested(strategy.get("cuts", None), "strategy.cuts", 4),
            widths=_nested(strategy.get("widths", None), "strategy.widths", 2),
            connector_width=None if cw is None else number(cw, "strategy.connector_width"),
            symmetry=None if sym is None else tuple(sym),
            central_fraction=num(strategy, "central_fraction", "strategy.central_fraction"),
            thickness=thickness(strategy, "strategy.thickness"),
            material=common["material"],
            elements=common["elements"],
            release=field(strategy, "release", str, "strategy.release")
            if "release" in strategy else "radial",
            wedge=field(strategy, "wedge", str, "strategy.wedge")
            if "wedge" in strategy else "incline",
            family=None if strategy.get("family", None) is None else field(
                strategy, "family", str, "strategy.family"),
            seam_gap=num(strategy, "seam_gap", "strategy.seam_gap")
            if strategy.get("seam_gap", None) is not None else SEAM_GAP,
        )

    def check(self, design: SlicedDesign, surface) -> list[str]:
        try:
            return check_layout(design, surface)[0]
        except (DesignError, SurfaceError) as exc:
            return [str(exc)]

    def build(self, design: SlicedDesign, surface) -> FrameworkBuild:
        return build_sliced(design, surface)

    # ----------------------------------------------------------- handles
    def handles(self, design: SlicedDesign, surface) -> list[Handle]:
        cuts = cuts_of(design, surface).reshape(-1, 2)
        out = []
        for o in orbits(design, surface):
            names = tuple(point_name(k) for k, _ in o.members)
            for k, _ in o.members:
                out.append(Handle(point_name(k), (float(cuts[k, 0]), float(cuts[k, 1])),
                                  "end" if k % 5 in END_SLOTS else "inner", k // 10,
                                  partners=tuple(n for n in names if n != point_name(k))))
        return sorted(out, key=lambda h: _order(h.name))

    def move_handle(self, design: SlicedDesign, surface, name: str, yz) -> SlicedDesign:
        n = design.n_slices
        names = {point_name(j): j for j in range(n * 10)}
        if name not in names:
            raise DesignError(f"the sliced strategy has no movable sample point {name!r}")
        j = names[name]
        sl = slicing(design, surface)
        cuts = cuts_of(design, surface)
        s, r = coordinates(surface, sl, cuts)
        moved = np.array(cuts).reshape(-1, 2)
        moved[j] = np.asarray(yz, dtype=float)
        s_j, r_j = coordinates(surface, sl, moved.reshape(cuts.shape))
        orbit = next(o for o in orbits(design, surface) if any(k == j for k, _ in o.members))
        g_j = dict(orbit.members)[j]
        value = _apply(g_j, float(s_j[j]), float(r_j[j]))  # mirrors are involutions
        if not np.all(np.isfinite(value)):
            raise DesignError(f"sample point {name} at ({yz[0]:.4g}, {yz[1]:.4g}) mm lies off "
                              "every chord of D")
        s, r = _set_orbit(s, r, orbit, value)
        return dataclasses.replace(design, cuts=self._points(design, surface, sl, s, r))

    @staticmethod
    def _points(design, surface, sl, s, r) -> np.ndarray:
        m = design.n_slices * 10
        j = np.arange(m)
        r = np.where(j % 5 == 0, 0.0, np.where(j % 5 == 4, 1.0, r))
        return points_at(surface, sl, j // 10, (j // 5) % 2, s, r).reshape(
            design.n_slices, 2, 5, 2)

    # --------------------------------------------------------- variables
    def variables(self, design: SlicedDesign, surface, widths: bool) -> VariableSpace:
        """Each orbit's representative: s in S_RANGE (every point), r in its
        slot's R_RANGES (inner points off a mirror); with widths, (w1, w2)
        in [WIDTH_MIN, WIDTH_MAX] per orbit of ribbons. Inside this box the
        lines of neighbouring slices cannot meet at their sample points and
        each line's points stay in order along its chord."""
        sl = slicing(design, surface)
        s, r = coordinates(surface, sl, cuts_of(design, surface))
        names, lo, hi, start = [], [], [], []
        for o in orbits(design, surface):
            j = o.representative
            nm = point_name(j)
            names.append(f"{nm}.s")
            lo.append(S_RANGE[0])
            hi.append(S_RANGE[1])
            start.append(s[j])
            if o.slot not in END_SLOTS and not o.fixed_r:
                a, b = R_RANGES[o.slot]
                names.append(f"{nm}.r")
                lo.append(a)
                hi.append(b)
                start.append(r[j])
        if widths:
            for group in ribbon_orbits(design, surface):
                k = group[0]
                rn = _ribbon_name(design, k)
                names += [f"{rn}.w1", f"{rn}.w2"]
                lo += [WIDTH_MIN, WIDTH_MIN]
                hi += [WIDTH_MAX, WIDTH_MAX]
                start += list(design.widths[k]) if design.widths is not None else [1.0, 1.0]
        lo, hi = np.array(lo, float), np.array(hi, float)
        return VariableSpace(tuple(names), lo, hi, np.clip(np.array(start, float), lo, hi))

    def repair(self, design, surface, space: VariableSpace, x: np.ndarray) -> np.ndarray:  # noqa: ARG002 - the Strategy protocol
        """Clip to the box (see ``variables``)."""
        return np.clip(np.asarray(x, dtype=float), space.lower, space.upper)

    def design_at(self, design: SlicedDesign, surface, space: VariableSpace,  # noqa: ARG002 - the Strategy protocol
                  x: np.ndarray) -> SlicedDesign:
        x = np.asarray(x, dtype=float)
        sl = slicing(design, surface)
        m = design.n_slices * 10
        s = np.empty(m)
        r = np.array([R_DEFAULT[j % 5] for j in range(m)])
        k = 0
        for o in orbits(design, surface):
            s_rep = float(x[k])
            k += 1
            r_rep = R_DEFAULT[o.slot]
            if o.slot not in END_SLOTS and not o.fixed_r:
                r_rep, k = float(x[k]), k + 1
            s, r = _set_orbit(s, r, o, (s_rep, r_rep))
        over: dict = {"cuts": self._points(design, surface, sl, s, r)}
        if k < len(x):
            w = np.ones((design.n_ribbons, 2)) if design.widths is None else np.array(
                design.widths, dtype=float)
            for group in ribbon_orbits(design, surface):
                w[group] = x[k:k + 2]
                k += 2
            over["widths"] = w
        return dataclasses.replace(design, **over)

    def describe(self, space: VariableSpace, x: np.ndarray) -> dict:
        return {"variables": {n: float(v) for n, v in zip(space.names, np.asarray(x, float),
                                                          strict=True)}}


def _set_orbit(s: np.ndarray, r: np.ndarray, orbit, value) -> tuple[np.ndarray, np.ndarray]:
    """Every member of ``orbit`` set from the representative's (s, r)."""
    s, r = np.array(s, dtype=float), np.array(r, dtype=float)
    s0, r0 = value
    if orbit.fixed_r:
        r0 = 0.5
    for k, g in orbit.members:
        s[k], r[k] = _apply(g, s0, r0)
        if k % 5 == MID_SLOT and orbit.fixed_r:
            r[k] = 0.5
    return s, r


def _order(name: str) -> tuple:
    k, rest = name[1:].split(".")
    return (int(k), rest[-1], "ABMCD".index(rest[0]))


SLICED = register(SlicedStrategy())
