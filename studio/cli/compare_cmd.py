"""``studio compare SCAN DESIGN_OR_RESULT``: a scan of the built part against its design.

Aligns the scan rigidly to the assembled ribbons and reports the alignment,
the distances to the design and to the target surface (RMS, 95th
percentile, maximum) and delta_C from the scan (docs/compare.md).
"""

from __future__ import annotations

import argparse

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
    if args.json is None:
        return write_stdout(_summary(out) + "\n")
    write_json(args.json, out, "compare")
    return 0
