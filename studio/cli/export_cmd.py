"""``studio export DESIGN_OR_RESULT --out DIR``: the fabrication files.

Reads a design, solve or optimize-result JSON (a file, or ``-`` for stdin) and
writes the precursor DXF files, the STL wedges, the placement sheet and the
report into DIR; prints the JSON summary on stdout and any flags on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from studio.cli import UserError


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "export",
        help="write the DXF, STL wedges, placement sheet and report of a design or result",
        description="Write the fabrication files of a design, solve or optimize result "
        "(see docs/export.md).",
    )
    p.add_argument("document", help="design, solve or optimize-result JSON file, or - for stdin")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--kerf", type=float, default=0.0, help="laser kerf in mm (default 0)")
    p.add_argument("--lines-arcs", action="store_true",
                   help="DXF with LINE and ARC entities only (no polylines, no text)")
    p.add_argument("--max-wedge-angle", type=float, default=85.0,
                   help="flag wedge faces steeper than this, degrees (default 85)")
    p.add_argument("--min-thickness", type=float, default=5.0,
                   help="wedge material under the lowest face point, mm (default 5)")
    p.add_argument("--bonding-length", type=float, default=2.0,
                   help="clamped length at each ribbon end, mm (default 2)")
    p.add_argument("--tolerance", type=float, default=1e-3,
                   help="largest chord error of a cut polyline, mm (default 0.001)")
    p.add_argument("--no-figure", action="store_true", help="skip the report PNG")
    p.add_argument("--platform", choices=("both", "single", "wedges"), default="both",
                   help="one merged platform.stl (single), the separate wedges (wedges) or "
                   "both (default: the wedges are what rides each site on release)")
    p.add_argument("--platform-faces", choices=("exact", "capped"), default="exact",
                   help="platform faces steeper than --max-wedge-angle: kept and flagged "
                   "(exact, default) or turned down to it, with the error reported (capped)")


def _read(source: str) -> dict:
    from studio.design.fileio import MAX_BYTES, FileError, decode_text, parse_json, read_bytes

    try:
        if source == "-":
            data = sys.stdin.buffer.read(MAX_BYTES + 1)
            if len(data) > MAX_BYTES:
                raise FileError(f"stdin holds more than the {MAX_BYTES / 2**20:.0f} MiB limit")
        else:
            data = read_bytes(source, "document", MAX_BYTES)
        doc = parse_json(decode_text(data, source), source)
    except FileError as exc:
        raise UserError(str(exc)) from None
    if not isinstance(doc, dict):
        raise UserError(f"{source} is not a JSON object")
    return doc


def _flag(exc) -> str:
    """An ExportOptions refusal in the words of the command line (--kerf for kerf)."""
    return str(exc).replace(exc.field, "--" + exc.field.replace("_", "-"), 1)


def run(args: argparse.Namespace) -> int:
    from studio.export import DocumentError, ExportOptions, export_all
    from studio.export.bundle import OptionError

    if not (0 < args.max_wedge_angle <= 180):
        raise UserError("--max-wedge-angle must be in (0, 180] degrees, "
                        f"got {args.max_wedge_angle}")
    try:
        opts = ExportOptions(
            kerf=args.kerf,
            lines_arcs=args.lines_arcs,
            tolerance=args.tolerance,
            bonding_length=args.bonding_length,
            min_thickness=args.min_thickness,
            max_wedge_angle=math.radians(args.max_wedge_angle),
            figure=not args.no_figure,
            platform=args.platform,
            platform_faces=args.platform_faces,
        )
    except OptionError as exc:
        raise UserError(_flag(exc)) from None
    if not args.out.strip():
        raise UserError("--out is empty: name the output folder (. for this one)")
    doc = _read(args.document)
    try:
        summary = export_all(doc, Path(args.out), opts)
    except OptionError as exc:  # an option that does not fit this design
        raise UserError(f"{args.document}: {_flag(exc)}") from None
    except DocumentError as exc:
        raise UserError(f"{args.document}: {exc}") from exc
    except ValueError as exc:  # geometry export cannot draw, e.g. an outline crossing itself
        raise UserError(f"{args.document}: {exc}") from exc
    except OSError as exc:  # export_all removed what it had written
        raise UserError(f"cannot write to {args.out}: {exc.strerror or exc}; "
                        "nothing was written") from None
    for flag in summary.flags:
        print(f"studio export: flag: {flag}", file=sys.stderr)
    json.dump(summary.to_json(), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0
