"""The interface between the optimiser and whatever it optimises.

A :class:`Problem` is a box-bounded minimisation over a few real design
variables (paper eqs. 12 and 17: the sample point coordinates, optionally the
normalised widths). The optimiser only ever calls ``repair``, ``evaluate`` and
``describe``; instances are pickled and sent once to each worker process, so
they must hold plain data (no open files, no GUI objects, no lambdas).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

#: the error measures of paper eqs. 9-11 and their weighted sum (eq. 12)
ERROR_KEYS = ("delta", "delta_C", "delta_e3", "delta_e1", "delta_theta")


@dataclass(frozen=True)
class Evaluation:
    """The outcome of one evaluation of a design; picklable plain data.

    ``fitness`` is the value minimised: the weighted error δ̄ (eq. 12, a
    fraction, 0.04 = 4 %) for a good design, the problem's penalty when the
    evaluation failed (``ok`` False, ``message`` says why).
    """

    fitness: float
    errors: dict[str, float]  # e.g. {"delta": .., "delta_C": .., "delta_e3": .., ...}
    ok: bool = True
    message: str = ""  # why an evaluation failed (solver error, invalid design)
    extra: dict = field(default_factory=dict)  # e.g. max strain, solver iterations

    def to_dict(self) -> dict:
        """Strict-JSON form (numpy values made plain, NaN made None)."""
        return _jsonable(
            {
                "fitness": float(self.fitness),
                "errors": {k: float(v) for k, v in self.errors.items()},
                "ok": bool(self.ok),
                "message": str(self.message),
                "extra": self.extra,
            }
        )


@runtime_checkable
class Problem(Protocol):
    """A box-bounded design problem; instances are picklable.

    ``evaluate`` must never raise: a failure returns an :class:`Evaluation`
    with ``ok=False`` and ``fitness == penalty``. ``repair`` maps any point of
    the box to a valid design (e.g. sample points outside the region D pulled
    inside); the optimiser applies it after every variation. An optional
    ``identity() -> dict`` (JSON data) names everything besides the variables
    that sets the fitness; checkpoints store it and resume refuses another.
    """

    names: tuple[str, ...]  # variable names, e.g. ("y_A", "z_A") or (..., "w1", "w2")
    lower: np.ndarray  # (n,) lower box bounds
    upper: np.ndarray  # (n,) upper box bounds
    penalty: float  # fitness given to failed evaluations (e.g. 10.0 = 1000 %)

    def repair(self, x: np.ndarray) -> np.ndarray: ...

    def evaluate(self, x: np.ndarray) -> Evaluation: ...

    def describe(self, x: np.ndarray) -> dict: ...


def failed(problem: Problem, message: str, **extra) -> Evaluation:
    """The evaluation of a design that could not be evaluated."""
    return Evaluation(
        fitness=float(problem.penalty), errors={}, ok=False, message=message, extra=extra
    )


def _jsonable(value):
    """Plain-Python, strict-JSON form of dicts/lists of numpy values."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None  # strict JSON has no NaN or Infinity
    return value
