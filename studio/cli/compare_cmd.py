"""``studio compare SCAN DESIGN_OR_RESULT``: a scan of the built part against its design.

Aligns the scan rigidly to the assembled ribbons and reports the alignment,
the distances to the design and to the target surface (RMS, 95th
percentile, maximum) and delta_C from the scan (docs/compare.md).
"""

from __future__ import annotations

import argparse
import sys

from studio.cli import UserError, check_output, write_json, write_stdout


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "compare",
        help="align a scan of the built part to its design and measure the difference",
        description="Read a scan (STL, PLY, OBJ, OFF mesh or an XYZ/PLY point cloud, mm), "
        "align it rigidly to the assembled design and report its distances to the design "
        "and to the target surface and delta_C (see docs/compare.md).",
    )
    p.add_argument("scan", metavar="SCAN", help="the scan file (mm)")
    p.add_argument("design", metavar="DESIGN_OR_RESULT",
                   help="a 'studio solve --json' result, or a project file or preset name "
                   "(solved first)")
    p.add_argument("--json", metavar="OUT", help="write the comparison here (- for stdout)")
    p.add_argument("--points", type=int, default=6000, metavar="M",
                   help="points the scan is sampled to (default 6000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampling (default 0)")
    p.add_argument("--scan-out", metavar="OUT.ply",
                   help="write the aligned scan points as a PLY cloud coloured by distance "
                   "(blue 0 to red at the 95th percentile or more) with the distances as "
                   "vertex properties")
    p.add_argument("--colour", choices=("design", "target"), default="design",
                   help="what --scan-out's colours measure the distance to (default design)")


def _summary(out: dict) -> str:
    a = out["alignment"]

    def fig(name, d):
        if d is None:
            return f"{name}: n/a"
        return (f"{name}: RMS {d['rms']:.4g} mm, 95th percentile {d['p95']:.4g} mm, "
                f"max {d['max']:.4g} mm")

    def pct(v):
        return "n/a" if v is None else f"{100 * v:.3f} %"

    t = a["translation"]
    return "\n".join([
        f"aligned {out['points']} scan points: rotation {a['angle']:.4g} rad, translation "
        f"({t[0]:.4g}, {t[1]:.4g}, {t[2]:.4g}) mm, trimmed residual {a['residual']:.4g} mm",
        fig("distance to the design", out["distance_to_design"]),
        fig("distance to the target", out["distance_to_target"]),
        f"delta_C from the scan {pct(out['delta_C'])} (the model's {pct(out['delta_C_model'])}),"
        f" centroid coverage {100 * out['centroid_coverage']:.1f} %",
    ])


def run(args: argparse.Namespace) -> int:
    from studio.assembly.compare import ScanError, compare, read_scan, solved_design
    from studio.assembly.simulate import SimulationError
    from studio.design.errors import DesignError

    check_output(args.json, "--json")
    check_output(args.scan_out, "--scan-out")
    if args.scan_out is not None and not args.scan_out.lower().endswith(".ply"):
        raise UserError(f"--scan-out {args.scan_out!r}: the file must end in .ply")
    if not 10 <= args.points <= 1_000_000:
        raise UserError(f"--points {args.points}: give 10 to 1000000")
    try:
        scan = read_scan(args.scan, max_points=args.points, seed=args.seed)
        doc, surface = solved_design(args.design)
        result = compare(scan, doc, surface, seed=args.seed)
    except (ScanError, DesignError, SimulationError) as exc:
        raise UserError(str(exc)) from None
    out = {"format": "buckle-studio-compare", "version": 1,
           "units": {"length": "mm", "angle": "rad"},
           "scan": str(args.scan), "design": str(args.design), **result.to_dict()}
    if args.scan_out is not None:
        _write_cloud(args.scan_out, result, args.colour)
    if args.json is None:
        return write_stdout(_summary(out) + "\n")
    write_json(args.json, out, "compare")
    return 0


def _write_cloud(target: str, result, colour: str) -> None:
    """The aligned scan as a binary PLY point cloud: colours for a viewer,
    the distances (mm) as the properties a script reads."""
    import numpy as np

    from studio.design.fileio import FileError, atomic_write

    d = result.to_target if colour == "target" and result.to_target is not None \
        else result.to_design
    top = float(np.percentile(d, 95)) or 1.0
    s = np.clip(d / top, 0.0, 1.0)
    rgb = (255 * np.column_stack([s, 1.0 - np.abs(2.0 * s - 1.0), 1.0 - s])).astype(np.uint8)
    to_target = result.to_target if result.to_target is not None else np.full(len(d), np.nan)
    rows = np.zeros(len(d), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                   ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                                   ("distance_design", "<f4"), ("distance_target", "<f4")])
    for i, name in enumerate("xyz"):
        rows[name] = result.points[:, i]
    rows["red"], rows["green"], rows["blue"] = rgb.T
    rows["distance_design"] = result.to_design
    rows["distance_target"] = to_target
    header = "\n".join([
        "ply", "format binary_little_endian 1.0",
        f"comment studio compare: coloured by the distance to the {colour}, mm",
        f"element vertex {len(d)}",
        "property float x", "property float y", "property float z",
        "property uchar red", "property uchar green", "property uchar blue",
        "property float distance_design", "property float distance_target",
        "end_header", ""]).encode("ascii")
    try:
        atomic_write(target, header + rows.tobytes(), "--scan-out output")
    except (FileError, OSError) as exc:
        raise UserError(f"cannot write {target}: {exc}") from None
    print(f"studio compare: wrote {target}", file=sys.stderr)
