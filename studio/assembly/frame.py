"""From a built ribbon (flat precursor + end loads) to the solver's frame model.

One two-node element per precursor segment; the section of an element is the
thin rectangle of the mean width of its two nodes (second-order accurate for
a smoothly tapered ribbon) and the ribbon's thickness. Both ends are clamped
and moved/rotated to their wedge states (the loads of studio.design.loads).
"""

from __future__ import annotations

import numpy as np

from studio.design.material import Material
from studio.design.ribbons import Ribbon
from studio.mechanics.model import FrameModel, Support, rectangle_section
from studio.mechanics.results import Solution
from studio.mechanics.solver import Options, imperfection_load


def ribbon_model(ribbon: Ribbon, material: Material) -> FrameModel:
    """The frame model of one ribbon assembled alone (mm, MPa).

    For the central strategy this is exact for the symmetric state: ribbon 0
    is centrosymmetric and the n-fold star loads the joint at O with zero net
    force and moment, so each ribbon is in equilibrium on its own.
    """
    p = ribbon.precursor
    n_el = len(p.S) - 1
    elements = np.column_stack([np.arange(n_el), np.arange(1, n_el + 1)])
    width = 0.5 * (p.width[:-1] + p.width[1:])
    e1 = 0.5 * (p.E1[:-1] + p.E1[1:])
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    sec = rectangle_section(width, p.thickness, material.E, material.nu)
    supports = tuple(
        Support(node=int(end.node), displacement=np.asarray(end.displacement, float),
                rotation=np.asarray(end.rotation, float))
        for end in ribbon.ends
    )
    return FrameModel(nodes=np.asarray(p.points, float), elements=elements, e1=e1,
                      supports=supports, **sec)


def model_document(model: FrameModel, solution: Solution | None = None) -> dict:
    """Everything an independent FE code needs to re-solve the model, as JSON data.

    Keys: nodes (N,3) mm; elements (M,2) 0-based node indices; per element E, G
    (MPa), A (mm^2), I_weak, I_strong, J (mm^4) and e1, the unit thickness
    direction (I_weak is the second moment for bending that moves the axis
    along e1); supports: node, prescribed displacement (mm) and rotation vector
    (rad, global frame, applied proportionally to the load factor) of each
    clamped end, all six DOFs fixed; loads (only if the model has dead loads):
    (N,6) forces N and moments N mm at load factor 1, scaled by it.

    imperfection, whenever the solver applies one (a flat model on the
    substrate whose supports do not rotate: nothing else picks the buckling
    side, and a code given the model without it stays flat and compressed):
    ``loads`` (N,6) dead nodal forces N and moments N mm, global frame, at
    full strength at load factor 0, decreasing linearly to zero at
    ``fade_out_at_load_factor`` and absent afterwards, so the final state
    carries none of it. solution: the solver's result for this model, whose
    path says how strong the bias was (a retry after dipping below the
    substrate triples it); without it, the first attempt's bias.
    """
    doc = {
        "nodes": model.nodes.tolist(),
        "elements": model.elements.tolist(),
        "sections": {
            "E": model.E.tolist(),
            "G": model.G.tolist(),
            "A": model.A.tolist(),
            "I_weak": model.I_weak.tolist(),
            "I_strong": model.I_strong.tolist(),
            "J": model.J.tolist(),
            "e1": model.e1.tolist(),
        },
        "supports": [
            {
                "node": s.node,
                "type": "clamped",
                "displacement": np.asarray(s.displacement, float).tolist(),
                "rotation": np.asarray(s.rotation, float).tolist(),
            }
            for s in model.supports
        ],
    }
    if model.loads is not None:
        doc["loads"] = np.asarray(model.loads, float).reshape(-1, 6).tolist()
    options = Options()
    if solution is not None and solution.path.imperfection is not None:
        options = Options(imperfection=solution.path.imperfection)
    bias = imperfection_load(model, options)
    if bias is not None:
        doc["imperfection"] = {
            "description": "dead nodal loads (N, N mm, global) that pick the buckling "
                           "side: full strength at load factor 0, faded linearly to zero "
                           "at fade_out_at_load_factor, absent afterwards",
            "loads": bias[0].tolist(),
            "fade_out_at_load_factor": bias[1],
        }
    return doc
