"""The precursor drawing for the laser cutter: the layers of Sec. 2.3 and 2.5.1.

- CUT_THICK: the thick layer's cut, the ribbons (reduced widths w') united at
  the central joint (with its solid hub where the strategy cuts the joint
  region as one, the caged framework), plus the registration marks.
- CUT_THIN: only for width-variable (sandwich) designs: the thin layer's cut at
  the full widths w(S), plus the same registration marks.
- BONDING: the clamped region at each end (the ribbon's end patch).
- ENGRAVE: end labels (ribbon number and end), a 10 mm scale bar, the design name.
- CENTROID: the flat centroid lines, for reference (not plotted).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from studio.export.curves import CHORD_TOL, resample_edge
from studio.export.document import Design
from studio.export.dxf import Drawing, Text, write_dxf
from studio.export.outline import (
    BONDING_LENGTH,
    RibbonOutline,
    bonding_patch,
    contours,
    framework_outlines,
    joint_hub,
    registration_marks,
    thin_outlines,
    union,
)

SCALE_BAR = 10.0  # mm
TEXT_HEIGHT = 2.5  # mm


@dataclass(frozen=True)
class Precursor:
    """The precursor drawing and the geometry it was made from."""

    drawing: Drawing
    thick: list[RibbonOutline]
    thin: list[RibbonOutline] | None
    thick_cut: Polygon | MultiPolygon
    thin_cut: Polygon | MultiPolygon | None
    marks: list[np.ndarray]
    hubs: tuple[Polygon, ...] = ()  # the thick layer's solid joint regions


def _label_position(ribbon, end: str, gap: float) -> tuple[float, float]:
    k = 0 if end == "L" else -1
    p = ribbon.centroid[k]
    q = ribbon.centroid[1] if end == "L" else ribbon.centroid[-2]
    out = (p - q) / np.linalg.norm(p - q)
    c = p + out * gap
    return float(c[0] - 0.5 * TEXT_HEIGHT), float(c[1] - 0.5 * TEXT_HEIGHT)


def build_precursor(
    design: Design,
    kerf: float = 0.0,
    bonding_length: float = BONDING_LENGTH,
    tol: float = CHORD_TOL,
) -> Precursor:
    """All layers of the precursor drawing (mm)."""
    d = Drawing()
    thick = framework_outlines(design, tol)
    hubs = [h for j in design.joints if (h := joint_hub(design, j, thick)) is not None]
    thick_cut = union(thick, kerf, hubs)
    thin = thin_outlines(design, tol) if design.sandwich else None
    thin_cut = None
    if thin is not None:
        # the thin layer's own (wider) arms make its hub, so it covers the thick one
        thin_hubs = [h for j in design.joints if (h := joint_hub(design, j, thin)) is not None]
        thin_cut = union(thin, kerf, thin_hubs)

    for ring in contours(thick_cut):
        d.add_loop("CUT_THICK", ring)
    if thin_cut is not None:
        for ring in contours(thin_cut):
            d.add_loop("CUT_THIN", ring)
    for rib, out in zip(design.ribbons, thick, strict=True):
        for end in rib.ends:
            if end.name in ("L", "R"):
                patch = bonding_patch(rib, out, end.name, bonding_length)
                for ring in contours(patch):
                    d.add_loop("BONDING", ring)
        # vertices on the curve, fine enough that the drawn length is Ls to ~1e-7
        d.add_path("CENTROID", resample_edge(rib.centroid, 0.1 * tol, balance=False))

    # the marks sit outside everything that is cut, identical in every file
    bounds = d.bounds(["CUT_THICK", "CUT_THIN"])
    marks = registration_marks(bounds)
    for m in marks:
        d.add_loop("CUT_THICK", m)
        if thin_cut is not None:
            d.add_loop("CUT_THIN", m)

    for rib in design.ribbons:
        for end in rib.ends:
            if end.name in ("L", "R"):
                pos = _label_position(rib, end.name, gap=2.0 + TEXT_HEIGHT)
                d.texts.append(Text("ENGRAVE", f"{rib.index}{end.name}", pos, TEXT_HEIGHT))
    minx, miny, _, _ = bounds
    y0 = miny - 20.0
    bar = np.array([(minx, y0), (minx + SCALE_BAR, y0), (minx + SCALE_BAR, y0 + 1.0),
                    (minx, y0 + 1.0)])
    d.add_loop("ENGRAVE", bar)
    d.texts.append(Text("ENGRAVE", f"{SCALE_BAR:g} mm", (minx, y0 + 2.0), TEXT_HEIGHT))
    d.texts.append(Text("ENGRAVE", design.name, (minx + SCALE_BAR + 5.0, y0), TEXT_HEIGHT))
    return Precursor(d, thick, thin, thick_cut, thin_cut, marks, tuple(hubs))


def write_precursor(
    pre: Precursor, out_dir: Path, lines_arcs: bool = False, tol: float = CHORD_TOL
) -> dict[str, Path]:
    """The combined file and one file per layer of film; returns role -> path."""
    out_dir = Path(out_dir)
    files = {
        "precursor": write_dxf(pre.drawing, out_dir / "precursor.dxf", None, lines_arcs, tol),
        "precursor_thick": write_dxf(
            pre.drawing, out_dir / "precursor_thick.dxf",
            ["CUT_THICK", "BONDING", "ENGRAVE", "CENTROID"], lines_arcs, tol,
        ),
    }
    if pre.thin_cut is not None:
        files["precursor_thin"] = write_dxf(
            pre.drawing, out_dir / "precursor_thin.dxf", ["CUT_THIN", "ENGRAVE"], lines_arcs, tol
        )
    return files
