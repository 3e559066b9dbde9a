"""``studio solve PRESET_OR_PROJECT``: build a design and simulate its assembly.

Writes the design document plus the assembled shape, the solver's path, the
stability of the final state, reactions, strains, the errors (eqs. 9-12) and
the frame model (docs/solve-json.md); without ``--json`` prints a summary.
"""

from __future__ import annotations

import argparse

from studio.cli import UserError, write_json, write_stdout
from studio.cli.design_cmd import add_design_arguments, document_from_args


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "solve",
        help="simulate the buckling assembly of a design and measure its errors",
        description="Build a design (central or caged strategy) and assemble it with the "
        "co-rotational beam solver (see docs/solve-json.md).",
    )
    add_design_arguments(p)
    p.add_argument("--json", metavar="OUT", help="write the solve document here (- for stdout)")
    p.add_argument("--path-json", metavar="OUT",
                   help="write the converged states along the release path (fractions, "
                   "positions, frames, strain, heights, flags; docs/path-json.md) here")
    p.add_argument("--animation", metavar="OUT.gif|OUT.mp4",
                   help="render the release path off-screen as a GIF or MP4 (gui extra)")
    p.add_argument("--animation-colour", choices=("strain", "height"), default="strain",
                   help="colour the animation by strain (%%) or by the height above the "
                   "substrate (mm); default strain")
    p.add_argument("--frames", type=int, default=41, metavar="N",
                   help="animation frames, uniform in the release fraction (default 41)")


def _summary(out: dict) -> str:
    from studio.design.profile import manufacturing_lines

    e = out["errors"]
    s = out["solver"]

    def pct(v):
        return "n/a" if v is None else f"{100 * v:.3f} %"

    apex = max(p[0] for r in out["ribbons"] for p in r["assembled"]["points"])
    per = [r for r in out["ribbons"] if "errors" in r] if len(s.get("solved_ribbons", [0])) > 1 \
        else []
    return "\n".join([
        f"assembled in {len(s['load_factors'])} steps, {sum(s['iterations'])} Newton iterations, "
        f"{1000 * s['wall_time']:.1f} ms" + (" (warm start)" if s["warm_start"] else ""),
        f"path measures: {', '.join(s['measures']) or 'none'}",
        f"stable: {out['stability']['stable']} (lowest eigenvalue "
        f"{out['stability']['lowest_eigenvalue']:.4g})",
        f"apex height X = {apex:.4f} mm, max strain {100 * out['strain']['max']:.4f} %",
        f"delta = {pct(e['delta'])}  (delta_C {pct(e['delta_C'])}, delta_e3 {pct(e['delta_e3'])}, "
        f"delta_e1 {pct(e['delta_e1'])}, delta_theta {pct(e['delta_theta'])})"
        + ("  mean over the ribbons (eq. 21)" if per else ""),
        *(f"  ribbon {r['index'] + 1}: delta {pct(r['errors']['delta'])} (delta_C "
          f"{pct(r['errors']['delta_C'])}, delta_e3 {pct(r['errors']['delta_e3'])}, delta_e1 "
          f"{pct(r['errors']['delta_e1'])}, delta_theta {pct(r['errors']['delta_theta'])})"
          for r in per),
        *manufacturing_lines(out["manufacturing"]),
        *(f"warning: {w}" for w in out.get("warnings", [])),
    ])


def run(args: argparse.Namespace) -> int:
    from studio.assembly.report import solve_document
    from studio.assembly.simulate import SimulationError, simulate
    from studio.design.errors import DesignError
    from studio.design.profile import manufacturing
    from studio.design.surfaces import resolve_surface

    _check_release_args(args)
    try:
        doc = document_from_args(args)
        surface = resolve_surface(doc.design.surface)
        sim = simulate(doc, surface=surface)
        out = solve_document(doc, sim, surface)
        # what the cut parts need (issue 12): narrowest width, strain, the wedges' ends
        out["manufacturing"] = manufacturing(sim.build, sim.max_strain)
    except (DesignError, SimulationError) as exc:
        raise UserError(str(exc)) from None
    path_lines = _release_outputs(args, doc, surface)
    if args.json is None:
        return write_stdout("\n".join([_summary(out), *path_lines]) + "\n")
    write_json(args.json, out, "solve")
    return 0


def _check_release_args(args: argparse.Namespace) -> None:
    """Refuse --path-json/--animation targets before anything is solved."""
    if args.path_json == "-" and args.json in (None, "-"):
        raise UserError("--path-json -: stdout already carries the "
                        + ("summary" if args.json is None else "solve document")
                        + "; give --path-json a file")
    if args.animation and not args.animation.lower().endswith((".gif", ".mp4")):
        raise UserError(f"--animation {args.animation!r}: the file must end in .gif or .mp4")
    if args.frames < 2:
        raise UserError(f"--frames {args.frames}: an animation needs at least 2")


def _release_outputs(args: argparse.Namespace, doc, surface) -> list[str]:
    """--path-json and --animation: the release path's states (one more
    solve along stops), written for scripts and/or rendered; summary lines."""
    if not (args.path_json or args.animation):
        return []
    from studio.assembly.path_states import release_path
    from studio.geometry.errors import StudioInputError

    try:
        path = release_path(doc, surface=surface)
    except StudioInputError as exc:
        raise UserError(f"release path: {exc}") from None
    lines = [f"release path: {path.n_states} states kept ({path.solves} solves, interpolation "
             f"within {path.interp_tol:.3g} mm), flags below the substrate at "
             f"{_fractions(path.dip_fractions)}, contact at {_fractions(path.contact_fractions)}"]
    if args.path_json:
        write_json(args.path_json, path.to_document(), "solve")
    if args.animation:
        try:
            from studio.export.animation import write_animation
        except ImportError as exc:
            raise UserError(f"--animation needs the gui extra (pyvista, imageio): {exc}") from None
        try:
            n = write_animation(path, args.animation, frames=args.frames,
                                colour=args.animation_colour)
        except StudioInputError as exc:
            raise UserError(str(exc)) from None
        lines.append(f"animation: {n} frames written to {args.animation}")
    return lines


def _fractions(values) -> str:
    return "none" if len(values) == 0 else ", ".join(f"{v:.3g}" for v in values)


