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

    try:
        doc = document_from_args(args)
        surface = resolve_surface(doc.design.surface)
        sim = simulate(doc, surface=surface)
        out = solve_document(doc, sim, surface)
        # what the cut parts need (issue 12): narrowest width, strain, the wedges' ends
        out["manufacturing"] = manufacturing(sim.build, sim.max_strain)
    except (DesignError, SimulationError) as exc:
        raise UserError(str(exc)) from None
    if args.json is None:
        return write_stdout(_summary(out) + "\n")
    write_json(args.json, out, "solve")
    return 0


