"""The flat 2D precursor: the planar centroid on the platform (X = 0) with the
target's arc length and in-plane curvature K1 = kappa1, its section frames,
width and thickness, and the outline the laser cuts.

The flat centroid comes out of the same integration as the target (state
psi, y, z with psi' = -kappa1, so that -E3' . E2 = kappa1 with E1 = -X and E2
= E3 x E1). Its reference orientation has the flat tangent at O along the
target tangent's horizontal direction; ``beta`` rotates it about O (rad,
right-hand about +X).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: outline samples per element
OUTLINE_PER_ELEMENT = 20


@dataclass(frozen=True)
class Precursor:
    """The flat ribbon at its N + 1 nodes (mm, rad), in the YZ plane.

    E1 = -X (the section normal, on the side of e1 at the apex), E3 the unit
    tangent, E2 = E3 x E1 (E3 turned +90 deg in the plane). ``left`` and
    ``right`` of the outline are the edges at +w'/2 and -w'/2 along E2.
    """

    S: np.ndarray  # (N+1,) mm
    points: np.ndarray  # (N+1, 3) mm, X = 0
    E1: np.ndarray  # (N+1, 3)
    E2: np.ndarray  # (N+1, 3)
    E3: np.ndarray  # (N+1, 3)
    width: np.ndarray  # (N+1,) w'(S), mm
    thickness: float  # mm
    beta: float  # rad, in-plane orientation about O
    outline_left: np.ndarray  # (M, 3) mm
    outline_right: np.ndarray  # (M, 3) mm

    @property
    def Ls(self) -> float:
        return float(self.S[-1])


def flat_state(states, center, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat centroid points (m, 3) and tangent angles psi (m,) from ODE states
    (m, 5), rotated by ``beta`` about O = ``center`` (2,)."""
    c, s = np.cos(beta), np.sin(beta)
    d = states[:, 3:] - center
    yz = center + np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]])
    return np.column_stack([np.zeros(len(yz)), yz]), states[:, 2] + beta


def flat_frames(psi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """E1, E2, E3 (m, 3) of the flat ribbon with tangent angles psi (rad from +Y)."""
    psi = np.asarray(psi, dtype=float)
    zero = np.zeros_like(psi)
    E3 = np.column_stack([zero, np.cos(psi), np.sin(psi)])
    E2 = np.column_stack([zero, -np.sin(psi), np.cos(psi)])
    E1 = np.column_stack([-np.ones_like(psi), zero, zero])
    return E1, E2, E3


def build_precursor(
    S_fine, states_fine, center, every: int, width_fine, thickness: float, beta: float
) -> Precursor:
    """The precursor from ODE states (m, 5) at fine arc lengths S_fine (mm),
    whose every ``every``-th sample is a node; width_fine is w'(S_fine) (mm)."""
    points, psi = flat_state(states_fine, np.asarray(center, dtype=float), beta)
    E1, E2, E3 = flat_frames(psi)
    half = 0.5 * np.asarray(width_fine)[:, None]
    nodes = slice(None, None, every)
    return Precursor(
        S=np.asarray(S_fine)[nodes],
        points=points[nodes],
        E1=E1[nodes],
        E2=E2[nodes],
        E3=E3[nodes],
        width=np.asarray(width_fine)[nodes],
        thickness=float(thickness),
        beta=float(beta),
        outline_left=points + half * E2,
        outline_right=points - half * E2,
    )
