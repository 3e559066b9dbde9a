"""How spread out a population is, in the box's own units.

An optimiser that has collapsed to copies of its best design stops finding
anything new; the diversity of every generation makes that visible (and can
trigger a restart, ``AGASettings.restart_diversity``). Variables are first
normalised to the box, z = (x − lower) / (upper − lower), so that a width in
[0.05, 1] and a coordinate in mm weigh alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: the spread of a population drawn uniformly in the box: sqrt(1/12)
UNIFORM_SPREAD = float(np.sqrt(1.0 / 12.0))


def box_normalised(xs: Sequence[Sequence[float]], lower, upper) -> np.ndarray:
    """The designs ``xs`` (m, n) mapped to [0, 1]^n; a fixed variable (no span) maps to 0."""
    x = np.asarray(xs, dtype=float).reshape(len(xs), -1)
    lo = np.asarray(lower, dtype=float)
    span = np.asarray(upper, dtype=float) - lo
    safe = np.where(span > 0, span, 1.0)
    return np.where(span > 0, (x - lo) / safe, 0.0)


def population_diversity(xs: Sequence[Sequence[float]], lower, upper) -> tuple[float, int]:
    """(spread, distinct) of a population of designs.

    spread: the mean distance of the box-normalised designs to their centroid,
    divided by sqrt(n) (dimensionless, a fraction of the box per variable): 0
    for identical copies, about 0.29 for a uniform draw in the box, 0.5 at most
    in 1 variable. distinct: the number of different designs (exact values).
    """
    if len(xs) == 0:
        return 0.0, 0
    z = box_normalised(xs, lower, upper)
    n = max(1, z.shape[1])
    spread = float(np.mean(np.linalg.norm(z - z.mean(axis=0), axis=1)) / np.sqrt(n))
    distinct = len({tuple(float(v) for v in x) for x in xs})
    return spread, distinct
