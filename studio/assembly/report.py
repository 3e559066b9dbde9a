"""The `studio solve` document: the design document plus the assembled shape.

It extends the design document of docs/design-json.md with, per ribbon, the
assembled node positions and section triads and the out-of-plane displacement
U1, and at the top level the solver's path, the stability of the final state,
the errors (eqs. 9-12; a framework's mean over its ribbons, eq. 21, and each
ribbon's own), the reactions and strains of the solved model, and under
"model" the frame model that was solved: ribbon 0 alone for the central
strategy, every ribbon with their joint for a caged framework
(docs/solve-json.md).
"""

from __future__ import annotations

import numpy as np

from studio.assembly.frame import model_document
from studio.assembly.simulate import Simulation
from studio.design.document import DesignDocument
from studio.design.output import design_document

SOLVE_FORMAT = "buckle-studio-solve"
SOLVE_VERSION = 1


def solve_document(doc: DesignDocument, sim: Simulation, surface=None) -> dict:
    """JSON data of a solved design (mm, N, N mm, MPa, rad)."""
    out = design_document(doc, surface, build=sim.build)
    out["format"] = SOLVE_FORMAT
    out["version"] = SOLVE_VERSION
    for rib, asm in zip(out["ribbons"], sim.ribbons, strict=True):
        rib["assembled"] = {
            "points": asm.points.tolist(),
            "triads": asm.triads.tolist(),
            "u1": asm.u1.tolist(),
        }
    sol = sim.solution
    path = sol.path
    solved = list(sim.build.solved)
    note = ("central strategy: ribbon 0 is solved alone (exact for the symmetric star); "
            "ribbon k is its rotation by k*pi/n about X") if solved == [0] and len(
        sim.build.ribbons) > 1 else (
        "every ribbon is solved in one frame model; the nodes named in 'joints' are one node")
    out["solver"] = {
        "solved_ribbon": solved[0],
        "solved_ribbons": solved,
        "note": note,
        "load_factors": [float(v) for v in path.load_factors],
        "iterations": [int(v) for v in path.iterations],
        "rejected_steps": int(path.rejected_steps),
        "measures": list(path.measures),
        "warm_start": bool(path.warm_start),
        "wall_time": float(path.wall_time),
    }
    out["stability"] = {
        "lowest_eigenvalue": float(sol.lowest_eigenvalue),
        "stable": bool(sol.stable),
    }
    # JSON has no NaN: an undefined measure (delta_theta of an untwisted target) is null
    errors = sim.errors.to_dict()
    out["errors"] = {k: (v if np.isfinite(v) else None) for k, v in errors.items()}
    out["weights"] = {"w_C": sim.weights[0], "w_e3": sim.weights[1], "w_e1": sim.weights[2]}
    if sim.ribbon_errors:
        # eq. 21: "errors" is the mean over the ribbons of these
        for rib, e in zip(out["ribbons"], sim.ribbon_errors, strict=True):
            rib["errors"] = {k: (v if np.isfinite(v) else None) for k, v in e.to_dict().items()}
    out["reactions"] = [
        {"node": s.node, "force": r[:3].tolist(), "moment": r[3:].tolist()}
        for s, r in zip(sim.model.supports, sol.reactions, strict=True)
    ]
    out["strain"] = {
        "per_element": sol.max_strain.tolist(),
        "max": float(np.max(sol.max_strain)),
        "elastic_limit": sim.elastic_strain,
        "elastic": sim.elastic,
    }
    out["warnings"] = sim.warnings
    out["model"] = model_document(sim.model, sol)
    return out
