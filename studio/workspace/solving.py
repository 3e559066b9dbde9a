"""Assembling, optimizing and exporting the document being edited: the
simulation and what the window reads of it, the optimizer's problem and its
best design put back, the fabrication files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from studio.workspace.documents import (
    as_document,
    design_of,
    strategy_of,
    surface_key,
    surface_of,
    with_design,
)
from studio.workspace.drawing import build
from studio.workspace.errors import DesignProblem, design_error


def warm_start_key(doc: Any) -> Any:
    """Designs with equal keys can warm-start from each other's solution."""
    d = design_of(doc)
    return (surface_key(doc), d.n_ribbons, d.elements, d.central_fraction, d.thickness,
            d.material, d.widths is None)


def simulate(doc: Any, start: Any = None):
    """Assemble the document's design (raises DesignProblem or SimulationError)."""
    from studio.assembly.simulate import SimulationError
    from studio.assembly.simulate import simulate as _simulate

    try:
        return _simulate(doc, surface=surface_of(doc), start=start)
    except SimulationError as exc:
        if getattr(exc, "stage", "") == "design":
            raise DesignProblem(str(exc)) from exc
        raise


def solution_of(sim: Any) -> Any:
    return getattr(sim, "solution", None)


def build_of(sim: Any) -> Any:
    return getattr(sim, "build", None)


def errors_of(sim: Any) -> dict[str, float]:
    errors = getattr(sim, "errors", None)
    if errors is None:
        return {}
    if isinstance(errors, dict):
        return {k: float(v) for k, v in errors.items()}
    return {k: float(v) for k, v in errors.to_dict().items()}


def ribbon_errors_of(sim: Any) -> list[dict[str, float]]:
    """Each ribbon's errors (fractions), when the ribbons were solved apart
    (a framework); empty when every ribbon is a copy of one (central)."""
    build_ = getattr(sim, "build", None)
    per = getattr(sim, "ribbon_errors", ()) or ()
    if build_ is None or len(getattr(build_, "solved", ())) <= 1:
        return []
    return [{k: float(v) for k, v in e.to_dict().items()} for e in per]


def max_strain_of(sim: Any) -> float | None:
    v = getattr(sim, "max_strain", None)
    return None if v is None else float(v)


def stable_of(sim: Any) -> bool | None:
    v = getattr(sim, "stable", None)
    return None if v is None else bool(v)


def build_problem(doc: Any, width_variables: bool):
    """The optimiser's problem for the document being edited (not a file)."""
    from studio.optimize.design_problem import DesignProblem

    return DesignProblem(as_document(doc), widths=width_variables)


def with_best(doc: Any, best_design: dict, best_x: Any) -> Any:
    """The document with the optimiser's best variables ``best_x`` put in, by
    the strategy's own map from variables to a design (sample points, end
    angles, widths). The widths are variables when ``best_x`` has their room."""
    design = design_of(doc)
    if best_x is None:
        raise DesignProblem("the optimiser's best design has no variables")
    x = np.asarray(best_x, dtype=float).ravel()
    surface = surface_of(doc)
    strategy = strategy_of(design)
    try:
        spaces = [strategy.variables(design, surface, w) for w in (False, True)]
        space = next((sp for sp in spaces if len(sp.names) == len(x)), None)
        named = best_design.get("variables") if isinstance(best_design, dict) else None
        if space is None or (isinstance(named, dict) and tuple(named) != space.names):
            raise DesignProblem(f"the optimiser's {len(x)} variables do not fit this "
                                f"{strategy.name} design (its layout changed since the run)")
        return with_design(doc, strategy.design_at(design, surface, space, x))
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc


def best_lines(doc: Any, best_design: dict, best_x: Any) -> list[np.ndarray]:
    """Target centroid lines of the best design so far (for the 3D view)."""
    best = with_best(doc, best_design, best_x)
    return [np.asarray(r.target.points, dtype=float) for r in build(best).ribbons]


def export(doc: Any, folder: Path):
    """Solve the document and write DXF, STL, placement and report into ``folder``.

    Export reads the solve document (design plus assembled shape); if the
    assembly fails the design document alone is exported.
    """
    from studio.assembly.report import solve_document
    from studio.design.output import design_document
    from studio.design.profile import manufacturing
    from studio.export import export_all

    doc = as_document(doc)
    surface = surface_of(doc)
    try:
        sim = simulate(doc)
        data = solve_document(doc, sim, surface)
        # the report's narrowest width, strain and ends, as `studio solve --json` has them
        data["manufacturing"] = manufacturing(sim.build, sim.max_strain)
    except Exception:  # noqa: BLE001 - export the flat design even when the assembly fails
        data = design_document(doc, surface)
    return export_all(data, Path(folder))


def flag_summary(flags: list[str]) -> str:
    """'16 steep wedges, 16 overlaps' from export flags (each names its wedges)."""
    counts: dict[str, int] = {}
    for f in flags:
        if "overlap" in f and f.startswith("wedges "):
            kind = "overlap"
        elif "exceeds" in f:
            kind = "steep wedge"
        elif "twist" in f:
            kind = "twisted end"
        elif f.startswith("bonded end "):
            kind = "narrow bonded end"
        elif f.startswith("wedge "):
            kind = "wedge mesh problem"
        else:
            kind = "placement note"
        counts[kind] = counts.get(kind, 0) + 1
    return ", ".join(f"{n} {k}{'s' if n != 1 else ''}" for k, n in counts.items())
