"""The frame model the solver takes, and the solution it returns: plain data.

Conventions (mm, N, MPa, rad):
- Every element is a straight two-node beam between ``nodes[elements[k, 0]]``
  and ``nodes[elements[k, 1]]`` in the reference (flat) configuration.
- ``e1[k]`` is the element's thickness direction (the ribbon's section normal,
  the precursor plane's normal for a flat ribbon), orthogonal to the chord.
  ``I_weak`` is the second moment for bending that displaces the axis along e1
  (curvature about e2 = e3 x e1), ``I_strong`` for bending in the ribbon's
  plane (displacement along e2), ``J`` the torsion constant.
- Nodes shared by several elements are rigid joints (6 DOF each).
- A clamped support fixes all six DOF of its node to the prescribed motion:
  at load factor ``lam`` the node sits at ``X0 + lam * displacement`` and its
  triad is ``expm(lam * skew(rotation)) @ R0`` (rotation vector in the global
  frame, applied incrementally, so angles past pi are fine).
- ``Support.dofs`` selects which of the six DOFs (ux, uy, uz, wx, wy, wz) are
  prescribed (default all: a clamp). A partly fixed rotation prescribes those
  spin components incrementally (their increments are lam-steps of
  ``rotation``); free DOFs of a support node are solved for.
- ``loads`` (N, 6) are dead nodal forces (N) and moments (N mm) in the global
  frame at load factor 1, scaled by the load factor. A dead moment acts on the
  spatial spin of its node.
- ``bias`` (N, 6) is a stated imperfection: dead nodal loads at full
  strength at load factor 0, decreasing linearly to nothing at
  ``lam = bias_end`` and absent afterwards (the final state carries none of
  it); what picks the buckling side of a flat ribbon whose supports do not
  rotate. None: the solver adds its own upward bias where it needs one
  (``studio.mechanics.solver.imperfection_load`` says which), as the
  models of the design bridge leave it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Support:
    """A clamped node moved and rotated to a prescribed end state."""

    node: int
    displacement: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) mm
    rotation: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) rotation vector, rad
    #: which DOFs (ux, uy, uz, wx, wy, wz) are prescribed; default: clamped
    dofs: tuple[bool, bool, bool, bool, bool, bool] = (True,) * 6


@dataclass(frozen=True)
class FrameModel:
    """Nodes, two-node beam elements with their sections, and clamped supports."""

    nodes: np.ndarray  # (N, 3) reference positions, mm
    elements: np.ndarray  # (M, 2) int node indices
    e1: np.ndarray  # (M, 3) unit thickness direction of each element's section
    E: np.ndarray  # (M,) Young's modulus, MPa
    G: np.ndarray  # (M,) shear modulus, MPa
    A: np.ndarray  # (M,) area, mm^2
    I_weak: np.ndarray  # (M,) mm^4, bending along e1 (out of the ribbon plane)
    I_strong: np.ndarray  # (M,) mm^4, bending along e2 (in the ribbon plane)
    J: np.ndarray  # (M,) torsion constant, mm^4
    supports: tuple[Support, ...] = ()
    #: optional fibre distance for strain output: half thickness and half width
    half_t: np.ndarray | None = None  # (M,) mm
    half_w: np.ndarray | None = None  # (M,) mm
    #: optional dead nodal loads at load factor 1: forces N, moments N mm (global)
    loads: np.ndarray | None = None  # (N, 6)
    #: optional stated imperfection load (N, 6; N, N mm, global) at lam = 0,
    #: faded out linearly by lam = bias_end; None: the solver's own bias
    bias: np.ndarray | None = None
    bias_end: float = 0.05

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])


def rectangle_section(width, thickness, E: float, nu: float) -> dict[str, np.ndarray]:
    """Thin-rectangle section properties (mm, MPa) as arrays keyed like FrameModel.

    A = w t, I_weak = w t^3/12, I_strong = t w^3/12, J = w t^3/3 (1 - 0.63 t/w),
    G = E / (2 (1 + nu)).
    """
    w = np.asarray(width, dtype=float)
    t = np.broadcast_to(np.asarray(thickness, dtype=float), w.shape)
    return {
        "E": np.full(w.shape, float(E)),
        "G": np.full(w.shape, float(E) / (2.0 * (1.0 + nu))),
        "A": w * t,
        "I_weak": w * t**3 / 12.0,
        "I_strong": t * w**3 / 12.0,
        "J": w * t**3 / 3.0 * (1.0 - 0.63 * t / w),
        "half_t": t / 2.0,
        "half_w": w / 2.0,
    }
