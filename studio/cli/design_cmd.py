"""``studio design PRESET_OR_PROJECT``: target ribbons, flat precursor, end loads.

Without ``--json`` prints a short summary; with ``--json OUT`` writes the design
document of docs/design-json.md (``-`` for stdout).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re

from studio.cli import UserError, write_json, write_stdout


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "design",
        help="target ribbons, flat precursor and end loads of a design",
        description="Build a design (central or caged strategy) on a preset surface or "
        "from a project file "
        "(see docs/design-json.md).",
    )
    add_design_arguments(p)
    p.add_argument("--json", metavar="OUT", help="write the design document here (- for stdout)")


def add_profile_arguments(p: argparse.ArgumentParser, width_profile_help: str) -> None:
    """--width-profile (its help says what the command does with it),
    --profile-controls and --min-width (mm)."""
    p.add_argument("--width-profile", metavar="moment|v0,v1,...", help=width_profile_help)
    p.add_argument("--profile-controls", type=int, metavar="k",
                   help="control values of --width-profile moment (2..16, default 8)")
    p.add_argument("--min-width", type=float, metavar="mm",
                   help="minimum manufacturable width of a width profile (mm, default 0.5)")


def add_design_arguments(p: argparse.ArgumentParser) -> None:
    """The source and design-variable options shared by design, solve and export."""
    p.add_argument("source", metavar="PRESET_OR_PROJECT",
                   help="a preset name (see 'studio presets') or a project JSON file")
    p.add_argument("--point", action="extend", nargs="+", metavar="y,z", default=None,
                   help="sample points A1, A2, ... (mm) of the L half, next to L first")
    p.add_argument("--ribbons", type=int, metavar="n", help="number of ribbons (default 8)")
    p.add_argument("--elements", type=int, metavar="N", help="elements per ribbon (default 60)")
    p.add_argument("--widths", metavar="w1,w2", help="normalised width variables in [0.05, 1]")
    add_profile_arguments(p, "central strategy: w-bar through k control values from the "
                          "joint to the bonded end, or 'moment' for the closed form EI kappa = "
                          "M0 - P X of a planar ribbon (docs/width-profiles.md)")
    p.add_argument("--central-fraction", type=float, metavar="a",
                   help="half length of the uniform centre, fraction of Ls (default 0.05)")
    p.add_argument("--thickness", metavar="t", help="thickness in mm, or a rule like Ls/900")
    p.add_argument("--strategy", choices=("central", "caged", "sliced"),
                   help="discretization strategy on a preset (default: the preset's own)")
    p.add_argument("--symmetry", metavar="MIRRORS",
                   help="caged strategy: mirrors whose partners move together, 'y', 'z', "
                   "'y,z' or 'none' (default: detected from the surface)")
    p.add_argument("--wedge", choices=("incline", "full"),
                   help="caged strategy: each wedge imposes its incline (what it builds, "
                   "default) or the whole target end frame (to compare the readings)")
    p.add_argument("--release", choices=("radial", "frame"),
                   help="bonding sites move radially (equal-biaxial release, default) or the "
                   "precursor is turned so the wedges impose the whole end frame")
    # let "--point -5,-12" through: argparse would take "-5,-12" for an option
    # (its own test accepts only plain negative numbers)
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.][\d.eE+-]*,")


def _pair(text: str, what: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = (float(v) for v in parts)
    except ValueError:
        raise UserError(f"{what} must be two numbers 'a,b', got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise UserError(f"{what} must be finite, got {text!r}")
    return a, b


def document_from_args(args):
    """The project or preset named by ``args.source`` with the command-line
    overrides of add_design_arguments applied (DesignError if bad)."""
    from studio.design.document import load_source

    doc = load_source(args.source)
    strategy = getattr(args, "strategy", None)
    if strategy and strategy != doc.design.strategy:
        from studio.design.strategy import strategy_named

        d = doc.design
        fresh = strategy_named(strategy).default_design(d.surface)
        shared = {f.name for f in dataclasses.fields(fresh)}
        common = {k: getattr(d, k) for k in ("material", "elements", "thickness", "release",
                                             "central_fraction", "n_ribbons", "phi0")
                  if k in shared and hasattr(d, k)}
        doc = dataclasses.replace(doc, design=dataclasses.replace(fresh, **common))
    over = _overrides(args, doc.design)
    if over:
        doc = dataclasses.replace(doc, design=dataclasses.replace(doc.design, **over))
    return _with_profile(args, doc)


def _with_profile(args, doc):
    """The document with --width-profile / --min-width / --profile-controls applied."""
    spec = getattr(args, "width_profile", None)
    k = getattr(args, "profile_controls", None)
    min_width = getattr(args, "min_width", None)
    if spec is None and k is None and min_width is None:
        return doc
    if doc.design.strategy != "central":
        raise UserError("--width-profile, --profile-controls and --min-width apply to the "
                        "central strategy (a caged ribbon's width is set by its cutting lines "
                        "and widths)")
    if spec is not None and getattr(args, "widths", None) is not None:
        raise UserError("--width-profile and --widths are exclusive: give one width scheme")
    if k is not None and (spec or "").strip() != "moment":
        raise UserError("--profile-controls sets the control count of --width-profile moment")
    over = {}
    if min_width is not None:
        over["min_width"] = min_width
    if spec is not None:
        over["widths"] = None
        if spec.strip() != "moment":
            over["width_profile"] = _profile_values(spec)
    design = dataclasses.replace(doc.design, **over)
    if spec is not None and spec.strip() == "moment":
        from studio.design.profile import DEFAULT_CONTROLS, moment_profile
        from studio.design.surfaces import resolve_surface

        profile = moment_profile(design, resolve_surface(design.surface),
                                 DEFAULT_CONTROLS if k is None else k)
        design = dataclasses.replace(design, width_profile=profile)
    return dataclasses.replace(doc, design=design)


def _profile_values(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"--width-profile must be 'moment' or numbers 'v0,v1,...', got "
                        f"{text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise UserError(f"--width-profile values must be finite, got {text!r}")
    return values


def _overrides(args, design) -> dict:
    out = {}
    caged = design.strategy != "central"  # a framework: caged or sliced
    if args.point:
        if caged:
            raise UserError("--point sets the central strategy's sample points A1, A2, ...; a "
                            "caged design's cutting lines are set in its project file or "
                            "moved in the studio")
        out["points"] = tuple(_pair(p, "--point") for p in args.point)
    if args.ribbons is not None:
        # a sliced design counts its slices; the connector is always one more
        out["n_slices" if design.strategy == "sliced" else "n_ribbons"] = args.ribbons
    if args.elements is not None:
        out["elements"] = args.elements
    if args.widths is not None:
        w = _pair(args.widths, "--widths")
        # a caged framework has (w1, w2) per ribbon: the option sets them all
        out["widths"] = (w,) * design.n_ribbons if caged else w
    if getattr(args, "wedge", None) is not None:
        if not caged:
            raise UserError("--wedge applies to the caged strategy (a central design's "
                            "release 'frame' makes its wedges impose the whole end frame)")
        out["wedge"] = args.wedge
    sym = getattr(args, "symmetry", None)
    if sym is not None:
        if not caged:
            raise UserError("--symmetry applies to the caged strategy (the central strategy "
                            "is n-fold symmetric by construction)")
        out["symmetry"] = () if sym.strip() == "none" else tuple(
            m.strip() for m in sym.split(",") if m.strip())
    if args.central_fraction is not None:
        out["central_fraction"] = args.central_fraction
    if args.release is not None:
        out["release"] = args.release
    if args.thickness is not None:
        try:
            out["thickness"] = float(args.thickness)
        except ValueError:
            out["thickness"] = args.thickness
    return out


def _summary(out: dict) -> str:
    r = out["ribbons"][0]
    surface = out["surface"]
    name = surface if isinstance(surface, str) else surface.get("name", "a surface spec")
    lines = [
        f"{out['strategy']['name']} strategy on {name}",
        f"ribbons: {len(out['ribbons'])}, elements {len(r['S']) - 1} each",
        f"Ls = {r['length']:.4f} mm, t = {r['thickness']:.5f} mm, "
        f"width {min(r['width']):.3f}..{max(r['width']):.3f} mm"
        + (f" (width profile, min_width {out['strategy']['min_width']:g} mm)"
           if out["strategy"].get("width_profile") else ""),
        f"precursor orientation beta = {math.degrees(r['precursor']['beta']):.3f} deg",
    ]
    for e in r["ends"]:
        u = e["displacement"]
        lines.append(
            f"end {e['name']}: U = ({u[0]:.4f}, {u[1]:.4f}, {u[2]:.4f}) mm, "
            f"|U| = {math.hypot(*u):.4f} mm, incline {math.degrees(e['incline']):.3f} deg, "
            f"twist {math.degrees(e['twist']):.2e} deg"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from studio.design.errors import DesignError
    from studio.design.output import design_document

    try:
        doc = document_from_args(args)
        out = design_document(doc)
    except DesignError as exc:
        raise UserError(str(exc)) from None
    if args.json is None:
        return write_stdout(_summary(out) + "\n")
    write_json(args.json, out, "design")
    return 0
