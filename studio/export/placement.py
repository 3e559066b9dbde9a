"""Bonding sites on the pre-stretched substrate and the prestrain they need.

The wedges are bonded onto the stretched substrate where the flat precursor's
ends lie (Fig. 1(d)); releasing the substrate carries each site to its target
end. A uniform radial release about the centre O maps a point at distance r to
r / (1 + eps), so each end needs eps = |p_precursor - O| / |p_target - O| - 1
(in the substrate plane YZ). When the ends need different values, or an end
does not move along its radius, one uniform biaxial prestrain cannot do it: the
sheet says so and lists every end.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from studio.export.document import Design
from studio.export.dxf import Drawing, Text, write_dxf
from studio.export.wedges import WedgeSet

#: prestrains that differ by less than this count as one (absolute strain)
UNIFORM_TOL = 1e-3
#: release directions within this of the radius count as radial (rad)
RADIAL_TOL = np.radians(0.5)


@dataclass(frozen=True)
class Site:
    """One bonding site: where its wedge goes on the stretched substrate."""

    ribbon: int
    end: str
    wedge: str  # the wedge's name
    precursor_point: np.ndarray  # (2,) (Y, Z) on the stretched substrate, mm
    target_point: np.ndarray  # (2,) (Y, Z) after release, mm
    prestrain: float  # eps this end needs (nan where its target is at O)
    off_radial: float  # rad between the precursor and target directions from O
    outline: np.ndarray  # (k, 2) wedge footprint at the site, mm


@dataclass(frozen=True)
class Biaxial:
    """The unequal biaxial prestrain that best carries the sites to their
    targets (least squares), for when no equal-biaxial one does."""

    strains: tuple[float, float]  # principal prestrains, larger first
    direction: float  # rad from +Y to the first principal direction, in [0, pi)
    misfit: float  # mm, the largest distance of a released site from its target


@dataclass(frozen=True)
class Placement:
    sites: list[Site]
    uniform: bool  # one radial prestrain serves every end
    prestrain: float | None  # that prestrain, when uniform
    note: str
    biaxial: Biaxial | None = None  # the best unequal biaxial prestrain, when not uniform


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0:
        return 0.0
    return float(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def best_biaxial(sites: list[Site], centre: np.ndarray) -> Biaxial | None:
    """The symmetric stretch U about O (two principal prestrains and their
    directions) that best maps every target end onto its site, p - O = U (t - O):
    what a substrate pre-stretched unequally along two axes does on release.
    None with fewer than two sites or a degenerate fit."""
    if len(sites) < 2:
        return None
    t = np.array([s.target_point - centre for s in sites])
    p = np.array([s.precursor_point - centre for s in sites])
    # U = [[a, b], [b, c]]: px = a tx + b ty, py = b tx + c ty
    rows = np.zeros((2 * len(sites), 3))
    rows[0::2, 0], rows[0::2, 1] = t[:, 0], t[:, 1]
    rows[1::2, 1], rows[1::2, 2] = t[:, 0], t[:, 1]
    (a, b, c), *_ = np.linalg.lstsq(rows, p.ravel(), rcond=None)
    U = np.array([[a, b], [b, c]])
    lam, vec = np.linalg.eigh(U)
    if not np.all(lam > 1e-9):
        return None
    # the released site is U^-1 (p - O); its distance from the target is the misfit
    released = np.linalg.solve(U, p.T).T
    misfit = float(np.max(np.linalg.norm(released - t, axis=1)))
    first = vec[:, 1]
    direction = float(np.arctan2(first[1], first[0]) % np.pi)
    return Biaxial((float(lam[1] - 1.0), float(lam[0] - 1.0)), direction, misfit)


def placement(design: Design, wedges: WedgeSet) -> Placement:
    """The sites of every wedge and the prestrain of every end."""
    O = design.centre[1:]
    by_end = {(w.ribbon, w.end): w for w in wedges.wedges}
    sites = []
    for rib in design.ribbons:
        for end in rib.ends:
            pp, pt = end.precursor_point[1:], end.target_point[1:]
            rt = float(np.linalg.norm(pt - O))
            eps = float(np.linalg.norm(pp - O) / rt - 1.0) if rt > 1e-9 else float("nan")
            w = by_end.get((rib.index, end.name))
            outline = (w.footprint + (pp - pt)) if w is not None else np.empty((0, 2))
            sites.append(Site(rib.index, end.name, w.name if w else "", pp, pt, eps,
                              _angle(pp - O, pt - O), outline))
    strains = np.array([s.prestrain for s in sites])
    finite = strains[np.isfinite(strains)]
    radial = all(s.off_radial <= RADIAL_TOL for s in sites)
    spread = float(finite.max() - finite.min()) if finite.size else 0.0
    uniform = bool(finite.size == len(sites) and radial and spread <= UNIFORM_TOL)
    if uniform:
        value = float(np.mean(finite))
        note = f"uniform radial prestrain {100 * value:.2f} % serves every end"
    else:
        value = None
        why = []
        if spread > UNIFORM_TOL:
            why.append(f"the ends need prestrains from {100 * finite.min():.2f} % "
                       f"to {100 * finite.max():.2f} %")
        if not radial:
            worst = max(s.off_radial for s in sites)
            why.append("some ends do not move along their radius "
                       f"(up to {np.degrees(worst):.1f} deg)")
        if finite.size < len(sites):
            why.append("some targets sit at the centre")
        note = "no single uniform prestrain: " + "; ".join(why) + " (see each site)"
    bi = None if uniform else best_biaxial(sites, O)
    if bi is not None:
        note += (f"; the best unequal biaxial prestrain, {100 * bi.strains[0]:.2f} % at "
                 f"{np.degrees(bi.direction):.1f} deg from Y and {100 * bi.strains[1]:.2f} % "
                 f"across, leaves released sites up to {bi.misfit:.2f} mm off their targets")
    return Placement(sites, uniform, value, note, bi)


def placement_drawing(
    pl: Placement, precursor_contours: list[np.ndarray], centre: np.ndarray | None = None
) -> Drawing:
    """SITES: site outlines, end markers and labels; PRECURSOR: the outline for reference.
    ``centre`` (Y, Z) is O, the default the origin."""
    centre = np.zeros(2) if centre is None else np.asarray(centre, dtype=float)
    d = Drawing()
    for ring in precursor_contours:
        d.add_loop("PRECURSOR", ring)
    for s in pl.sites:
        if len(s.outline):
            d.add_loop("SITES", s.outline)
        # a small diamond where the ribbon end lies
        r = 0.5
        c = s.precursor_point
        d.add_loop("SITES", c + np.array([(r, 0), (0, r), (-r, 0), (0, -r)]))
        label = f"{s.ribbon}{s.end}"
        if np.isfinite(s.prestrain):
            label += f" eps={100 * s.prestrain:.2f}%"
        # the label sits outside the site, away from the centre
        out = c - centre
        out = out / np.linalg.norm(out) if np.linalg.norm(out) > 0 else np.array([1.0, 0.0])
        reach = float(np.max((s.outline - c) @ out)) if len(s.outline) else 0.0
        pos = c + out * (max(reach, 0.0) + 2.0)
        if out[0] < 0:  # text runs left to right: start it further out on the left
            pos = pos + np.array([-1.0 * len(label), 0.0])
        d.texts.append(Text("SITES", label, (float(pos[0]), float(pos[1]) - 0.75), 1.5))
    if d.loops:
        minx, miny, _, _ = d.bounds()
        d.texts.append(Text("SITES", pl.note, (minx, miny - 10.0), 2.0))
    return d


def write_placement(pl: Placement, precursor_contours: list[np.ndarray], out_dir: Path,
                    lines_arcs: bool = False, centre: np.ndarray | None = None) -> Path:
    return write_dxf(placement_drawing(pl, precursor_contours, centre),
                     Path(out_dir) / "placement.dxf", lines_arcs=lines_arcs)


def site_records(pl: Placement) -> list[dict]:
    """The sites as plain JSON records (mm, %, deg)."""
    return [
        {
            "ribbon": s.ribbon,
            "end": s.end,
            "wedge": s.wedge,
            "site": [float(v) for v in s.precursor_point],
            "target": [float(v) for v in s.target_point],
            "prestrain": None if not np.isfinite(s.prestrain) else float(s.prestrain),
            "off_radial_deg": float(np.degrees(s.off_radial)),
            "outline": np.round(s.outline, 6).tolist(),
        }
        for s in pl.sites
    ]
