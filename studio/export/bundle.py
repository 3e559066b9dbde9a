"""Everything a lab takes to its machines, from one document, into one folder.

``export_all`` is what ``studio export`` and the GUI's File > Export call.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from studio.design.fileio import atomic_write, fsync_dir
from studio.design.profile import manufacturing_lines
from studio.export.curves import CHORD_TOL
from studio.export.document import Design, DocumentError, load_design
from studio.export.outline import BONDING_LENGTH, contours, fused_pairs, joint_centre
from studio.export.placement import placement, site_records, write_placement
from studio.export.platform import FACE_CHOICES, PlatformOptions, build_platform, platform_record
from studio.export.precursor import build_precursor, write_precursor
from studio.export.report import wedge_records, write_figure
from studio.export.wedges import (
    WedgeOptions,
    _stl,
    build_wedges,
    check_mesh,
    overlaps,
    write_wedges,
)
from studio.geometry.errors import StudioInputError

SUMMARY_FORMAT = "buckle-studio-export"
SUMMARY_VERSION = 1
PLATFORM_CHOICES = ("both", "single", "wedges")


@dataclass(frozen=True)
class ExportOptions:
    """Export settings (mm, rad)."""

    kerf: float = 0.0  # laser kerf; the cut is offset outwards by kerf / 2
    lines_arcs: bool = False  # DXF with LINE and ARC entities only
    tolerance: float = CHORD_TOL  # largest chord error of a cut polyline
    bonding_length: float = BONDING_LENGTH  # clamped length at each end
    wedge_margin: float = 1.0  # around the bonding region on the wedge face
    min_thickness: float = 5.0  # wedge material under the lowest face point
    max_wedge_angle: float = float(np.radians(85.0))  # steeper faces are flagged
    bed_spacing: float = 5.0  # between wedges on the print bed
    figure: bool = True  # draw the report PNG
    #: "both" (default: the one-piece platform.stl and the separate wedges, which
    #: are what rides a site on the substrate's release), "single" or "wedges"
    platform: str = "both"
    #: steep platform faces: "exact" (flagged) or "capped" at max_wedge_angle
    platform_faces: str = "exact"

    def __post_init__(self) -> None:
        if self.platform not in PLATFORM_CHOICES:
            raise OptionError("platform", "platform must be one of "
                              f"{', '.join(PLATFORM_CHOICES)}, got {self.platform!r}")
        if self.platform_faces not in FACE_CHOICES:
            raise OptionError("platform_faces", "platform_faces must be one of "
                              f"{', '.join(FACE_CHOICES)}, got {self.platform_faces!r}")
        for name, (lo, hi, lo_open) in OPTION_BOUNDS.items():
            v = getattr(self, name)
            ok = (isinstance(v, (int, float)) and not isinstance(v, bool)
                  and (lo < v if lo_open else lo <= v) and v <= hi)
            if not ok:
                left = "(" if lo_open else "["
                raise OptionError(name, f"{name} must be in {left}{lo:g}, {hi:g}], got {v!r}")


class OptionError(StudioInputError, ValueError):
    """An export option out of its range; ``field`` names it."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


#: field -> (low, high, low excluded); beyond these the cut or the wedges are
#: meaningless, and a tiny tolerance multiplies the vertices without bound
#: (1e-5 mm: 12 MB of DXF for the hemisphere; 1e-12 mm ran out of memory)
OPTION_BOUNDS = {
    "kerf": (0.0, 5.0, False),  # mm; a laser's kerf is 0.05-0.5 mm
    "tolerance": (1e-5, 1.0, False),  # mm
    "bonding_length": (0.0, 1000.0, True),  # mm; also < half of every ribbon
    "wedge_margin": (0.0, 100.0, False),  # mm
    "min_thickness": (0.0, 1000.0, False),  # mm
    "max_wedge_angle": (0.0, float(np.pi), True),  # rad
    "bed_spacing": (0.0, 1000.0, False),  # mm
}


@dataclass
class ExportSummary:
    """What was written and what the lab must know (the body of ``report.json``)."""

    out_dir: Path
    files: dict[str, Path]
    flags: list[str]
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def flagged_wedges(self) -> list[str]:
        return [w["name"] for w in self.data.get("wedges", []) if w["flags"]]

    def to_json(self) -> dict[str, Any]:
        return {
            **self.data,
            "flags": list(self.flags),
            "files": {k: str(Path(p).relative_to(self.out_dir)) for k, p in self.files.items()},
        }


def _floats(d: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, float) and not np.isfinite(v):
            out[k] = None  # JSON has no NaN
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[k] = v
        elif isinstance(v, dict):
            out[k] = _floats(v)
    return out


def export_all(
    document: dict, out_dir: Path, options: ExportOptions | None = None
) -> ExportSummary:
    """Write the DXF, STL, placement and report files for ``document`` into ``out_dir``.

    ``document`` is a design, solve or optimize-result dict (as their ``--json``
    output). Raises :class:`studio.export.document.DocumentError` on a document
    export cannot read. All or nothing: every file is first written (fsynced)
    into a hidden staging folder inside ``out_dir`` and only moved in (renames,
    which need no space) when all of them are complete; on any failure (a full
    disk: OSError) the staging folder and any folder this call created are
    removed and the files of an earlier export stay as they were.
    """
    opt = options or ExportOptions()
    if not str(out_dir).strip():  # Path("") would be the current folder
        raise DocumentError("the output folder path is empty")
    out_dir = Path(out_dir)
    design: Design = load_design(document)  # refuse a bad document before touching the disk
    shortest = min(design.ribbons, key=lambda r: r.length)
    if not 2.0 * opt.bonding_length < shortest.length:
        raise OptionError("bonding_length",
                          f"bonding_length {opt.bonding_length:g} mm at each end leaves "
                          f"nothing of ribbon {shortest.index} ({shortest.length:.4g} mm long)")
    created: list[Path] = []
    staging: Path | None = None
    try:
        created.extend(_missing_folders(out_dir))
        out_dir.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".studio-export-", dir=out_dir))
        summary = _export_into(design, staging, opt)
        moved = _move_in(staging, out_dir, created)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for folder in reversed(created):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty: never a file that was there before
        raise
    shutil.rmtree(staging, ignore_errors=True)
    summary.out_dir = out_dir
    summary.files = {k: moved[Path(p)] for k, p in summary.files.items()}
    return summary


def _missing_folders(folder: Path) -> list[Path]:
    """The folders ``mkdir -p folder`` would create, outermost first."""
    missing = []
    p = folder
    while not p.exists() and not p.is_symlink():
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    return list(reversed(missing))


def _move_in(staging: Path, out_dir: Path, created: list[Path]) -> dict[Path, Path]:
    """Rename every staged file to its place under ``out_dir`` (report.json last,
    so its presence means a complete export); returns staged -> final path."""
    staged = sorted((p for p in staging.rglob("*") if p.is_file()),
                    key=lambda p: (p.name == "report.json", str(p)))
    moved = {}
    for src in staged:
        dst = out_dir / src.relative_to(staging)
        if not dst.parent.exists():
            created.extend(_missing_folders(dst.parent))
            dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)
        moved[src] = dst
    for folder in {out_dir, *(moved[p].parent for p in moved)}:
        fsync_dir(folder)
    return moved


def _export_into(design: Design, out_dir: Path, opt: ExportOptions) -> ExportSummary:
    """Every file of the export of ``design``, written into ``out_dir``."""
    flags: list[str] = []

    pre = build_precursor(design, opt.kerf, opt.bonding_length, opt.tolerance)
    files: dict[str, Path] = dict(write_precursor(pre, out_dir, opt.lines_arcs, opt.tolerance))
    parts = len(getattr(pre.thick_cut, "geoms", [pre.thick_cut]))
    if parts > 1:
        flags.append(f"the thick layer's cut falls into {parts} separate parts: the "
                     "framework is not one piece")
    fused = fused_pairs(design, pre.thick)
    for a, b, area, reach in fused:
        flags.append(f"ribbons {a} and {b} overlap on the flat precursor outside the joint "
                     f"({area:.2f} mm^2, out to {reach:.1f} mm from it): the cut fuses them there")

    wopt = WedgeOptions(opt.bonding_length, opt.wedge_margin, opt.min_thickness,
                        opt.max_wedge_angle, opt.bed_spacing)
    ws = build_wedges(design, wopt)
    for w in ws.wedges:
        problems = check_mesh(w.mesh)
        if problems:
            flags.append(f"wedge {w.name}: " + ", ".join(problems))
        if "steep" in w.flags:
            flags.append(
                f"wedge {w.name}: face at {np.degrees(w.face_angle):.1f} deg exceeds the "
                f"{np.degrees(opt.max_wedge_angle):.1f} deg limit"
                + (" and overhangs (needs supports)" if "overhang" in w.flags else "")
            )
        if "twist" in w.flags and w.twist is not None:
            flags.append(
                f"wedge {w.name}: the end needs a twist of {np.degrees(w.twist):.2f} deg about "
                "e1 that the wedge cannot build; the ribbon lands turned by it"
            )
    clashes = overlaps(ws.wedges)
    for wa, wb, area in clashes:
        flags.append(f"wedges {wa} and {wb} overlap by {area:.2f} mm^2 where they stand after "
                     "release: print platform.stl (--platform single or both), which merges them, "
                     "or reduce the margin")
    if opt.platform in ("both", "wedges"):
        files.update(write_wedges(ws, out_dir / "wedges", opt.bed_spacing))
    plat_rec = None
    if opt.platform in ("both", "single"):
        plat = build_platform(ws.wedges, wopt, PlatformOptions(faces=opt.platform_faces,
                                                               max_angle=opt.max_wedge_angle))
        for problem in plat.problems:
            flags.append(f"platform: {problem}")
        for f in plat.faces:
            if f.error > 0:
                flags.append(f"platform: face of {f.wedge} capped at {np.degrees(f.angle):.1f} "
                             f"deg, {np.degrees(f.error):.1f} deg off the design's incline")
            elif f.angle > np.pi / 2 + 1e-9:
                flags.append(f"platform: face of {f.wedge} overhangs at "
                             f"{np.degrees(f.angle):.1f} deg: print it with supports or "
                             "export with --platform-faces capped")
            if f.clear < 1.0:
                flags.append(f"platform: {100 * (1 - f.clear):.0f} % of the bonded region "
                             f"of {f.wedge} lies in a neighbour's cell and is cut away")
        steep = [f for f in plat.faces if f.error == 0 and f.angle > opt.max_wedge_angle]
        if steep:
            worst = max(f.angle for f in steep)
            flags.append(f"platform: {len(steep)} wedge faces steeper than "
                         f"{np.degrees(opt.max_wedge_angle):.1f} deg kept at the design's "
                         f"angle (up to {np.degrees(worst):.1f} deg; to 90 deg an upright wall "
                         "prints without supports, beyond it overhangs); --platform-faces "
                         f"capped turns them to {np.degrees(opt.max_wedge_angle):.1f} deg, "
                         f"{np.degrees(worst - opt.max_wedge_angle):.1f} deg off their incline")
        path = out_dir / "platform.stl"
        atomic_write(path, _stl(plat.mesh), "STL file")
        files["platform"] = path
        plat_rec = platform_record(plat)
        plat_rec["faces_choice"] = opt.platform_faces

    thick_rings = contours(pre.thick_cut)
    pl = placement(design, ws)
    if not pl.uniform:
        flags.append(pl.note)
    files["placement"] = write_placement(pl, thick_rings, out_dir, opt.lines_arcs,
                                         design.centre[1:])

    thin_rings = contours(pre.thin_cut) if pre.thin_cut is not None else None
    made = design.manufacturing or {}
    for e in made.get("ends", []):
        if not e["wide_enough"]:
            flags.append(f"bonded end {e['ribbon']}{e['name']} is {e['width']:.3f} mm wide: "
                         f"narrower than the {made['wedge_min_width']:g} mm a wedge's bonding "
                         "face holds")
    if opt.figure:
        notes = [f"cut: {parts} part{'s' if parts > 1 else ''}, {len(design.ribbons)} ribbons"
                 + (f", joint hub {sum(h.area for h in pre.hubs):.2f} mm^2" if pre.hubs else "")]
        if pre.thin_cut is not None:
            notes.append(f"sandwich: thin layer (CUT_THIN) {pre.thin_cut.area:.1f} mm^2 at "
                         f"eq. 8's width, thick layer {pre.thick_cut.area:.1f} mm^2")
        if made:
            notes.extend(manufacturing_lines(made))
        if fused:
            notes.append("fused outside the joint: " + ", ".join(
                f"{a}-{b} (to {reach:.1f} mm)" for a, b, _, reach in fused))
        files["figure"] = write_figure(design, thick_rings, thin_rings, pl, ws,
                                       out_dir / "report.png", notes)

    n_holes = sum(len(p.interiors) for p in getattr(pre.thick_cut, "geoms", [pre.thick_cut]))
    data: dict[str, Any] = {
        "format": SUMMARY_FORMAT,
        "version": SUMMARY_VERSION,
        "units": "mm",
        "design": design.name,
        "strategy": _floats(design.strategy),
        "material": _floats(design.material),
        "solved": design.solved,
        "errors": _floats(design.errors),
        "ribbon_errors": {str(r.index): _floats(r.errors) for r in design.ribbons if r.errors},
        "max_strain": design.max_strain,
        "thickness": {str(r.index): r.thickness for r in design.ribbons},
        "lengths": {str(r.index): r.length for r in design.ribbons},
        "precursor": {
            "sandwich": design.sandwich,
            "thick_area": float(pre.thick_cut.area),
            "thin_area": None if pre.thin_cut is None else float(pre.thin_cut.area),
            "contours": len(thick_rings),
            "holes": n_holes,
            "parts": parts,
            "joints": [
                {"name": j.name, "members": [list(m) for m in j.members],
                 "centre": [float(v) for v in joint_centre(design, j)], "radius": j.radius,
                 "solid": j.solid}
                for j in design.joints
            ],
            "hub_area": float(sum(h.area for h in pre.hubs)),
            "fused": [{"ribbons": [a, b], "area": area, "reach": reach}
                      for a, b, area, reach in fused],
            "kerf": opt.kerf,
            "tolerance": opt.tolerance,
            "lines_arcs": opt.lines_arcs,
            "bonding_length": opt.bonding_length,
        },
        "prestrain": {
            "uniform": pl.uniform,
            "value": pl.prestrain,
            "note": pl.note,
            "biaxial": None if pl.biaxial is None else {
                "strains": list(pl.biaxial.strains),
                "direction_deg": float(np.degrees(pl.biaxial.direction)),
                "misfit": pl.biaxial.misfit,
            },
            "sites": site_records(pl),
        },
        "wedges": [
            {**rec, "overlaps": sorted({b if a == rec["name"] else a
                                        for a, b, _ in clashes if rec["name"] in (a, b)})}
            for rec in wedge_records(ws, out_dir)
        ],
        "wedge_overlaps": [{"wedges": [a, b], "area": area} for a, b, area in clashes],
        "wedge_lift": ws.lift,
        "platform": plat_rec,
        "max_wedge_angle_deg": float(np.degrees(opt.max_wedge_angle)),
        "min_thickness": opt.min_thickness,
        "history": len(design.history),
        # narrowest cut width, largest strain, each bonded end against its wedge
        # (studio.design.profile.manufacturing, from a solve document; null otherwise)
        "manufacturing": design.manufacturing,
    }
    summary = ExportSummary(out_dir, files, flags, data)
    report_path = out_dir / "report.json"
    summary.files["report"] = report_path
    atomic_write(report_path, json.dumps(summary.to_json(), indent=2, allow_nan=False) + "\n",
                 "export report")
    return summary
