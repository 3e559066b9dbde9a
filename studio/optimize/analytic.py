"""Cheap analytic problems with the :class:`~studio.optimize.problem.Problem`
interface: for the optimiser's tests and for trying settings without a solver.

They live in the package (not in tests/) so that spawned worker processes can
unpickle them by module name.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from dataclasses import dataclass, field, fields

import numpy as np

from studio.optimize.problem import Evaluation, failed


@functools.lru_cache(maxsize=8)
def _rotation(n: int) -> np.ndarray:
    """A fixed random rotation of R^n (the same in every process)."""
    q, r = np.linalg.qr(np.random.default_rng(20_240_000 + n).standard_normal((n, n)))
    return q * np.sign(np.diag(r))


@dataclass(frozen=True)
class AnalyticProblem:
    """Minimise a test function over a box, optionally with a disc constraint
    and a failing region.

    kind: "sphere" (mean squared distance to ``centre``), "ellipsoid" (the
    same with weights 1 to 1000 spaced evenly in log over the variables: an
    ill-conditioned valley), "rotated" (that ellipsoid turned by a fixed
    random rotation: its valley runs across every variable, as it does when
    design variables are coupled, so moving one variable at a time is of little
    use), "rastrigin"
    (multi-modal, minimum 0 at ``centre``) or "steps" (the sphere rounded
    down to multiples of ``step``: flat almost everywhere, for testing that
    refinement keeps only improvements).
    disc: when > 0, the first two variables must lie in the disc of that
    radius about the origin; ``repair`` pulls points outside onto it (like a
    sample point pulled back into the region D).
    fail_above: designs with x[0] > fail_above fail (``ok`` False, penalty),
    like a solver that does not converge in part of the design space.
    raise_above: designs with x[0] > raise_above make ``evaluate`` raise, to
    test the optimiser's safety net (a real problem must never raise).
    crash_above: designs with x[0] > crash_above kill the worker process
    evaluating them (like a segfault in compiled code); in the main process
    they raise instead, never killing the caller.
    """

    n: int = 2
    kind: str = "sphere"
    centre: tuple[float, ...] = ()
    low: float = -1.0
    high: float = 1.0
    disc: float = 0.0
    fail_above: float | None = None
    raise_above: float | None = None
    crash_above: float | None = None
    step: float = 0.05
    penalty: float = 10.0
    names: tuple[str, ...] = field(init=False)
    lower: np.ndarray = field(init=False)
    upper: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if self.kind not in ("sphere", "ellipsoid", "rotated", "rastrigin", "steps"):
            raise ValueError(f"unknown kind {self.kind!r}")
        centre = self.centre or (0.3,) * self.n
        if len(centre) != self.n:
            raise ValueError("centre must have n values")
        object.__setattr__(self, "centre", tuple(float(c) for c in centre))
        object.__setattr__(self, "names", tuple(f"x{i}" for i in range(self.n)))
        object.__setattr__(self, "lower", np.full(self.n, float(self.low)))
        object.__setattr__(self, "upper", np.full(self.n, float(self.high)))

    def repair(self, x: np.ndarray) -> np.ndarray:
        x = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)
        if self.disc > 0:
            r = float(np.hypot(x[0], x[1]))
            if r > self.disc:
                x = x.copy()
                x[:2] *= self.disc / r
        return x

    def evaluate(self, x: np.ndarray) -> Evaluation:
        x = np.asarray(x, dtype=float)
        if self.crash_above is not None and x[0] > self.crash_above:
            if multiprocessing.parent_process() is not None:
                os._exit(3)
            raise RuntimeError("analytic problem crashing on purpose")
        if self.raise_above is not None and x[0] > self.raise_above:
            raise RuntimeError("analytic problem raising on purpose")
        if self.fail_above is not None and x[0] > self.fail_above:
            return failed(self, "in the failing region", x0=float(x[0]))
        if self.disc > 0 and np.hypot(x[0], x[1]) > self.disc * (1 + 1e-12):
            return failed(self, "outside the disc")
        d = x - np.asarray(self.centre)
        sq = float(np.mean(d**2))
        if self.kind == "sphere":
            f = sq
        elif self.kind in ("ellipsoid", "rotated"):
            weights = np.logspace(0.0, 3.0, self.n) if self.n > 1 else np.ones(1)
            r = _rotation(self.n) @ d if self.kind == "rotated" else d
            f = float(np.mean(weights * r**2))
        elif self.kind == "steps":
            f = self.step * np.floor(sq / self.step)
        else:
            f = float(np.mean(d**2 - 0.1 * np.cos(2 * np.pi * 3 * d) + 0.1))
        # stand-ins for δC, δe3*, δe1* so reports have the real keys
        errors = {
            "delta": f,
            "delta_C": float(np.mean(np.abs(d))),
            "delta_e3": float(abs(d[0])),
            "delta_e1": float(abs(d[-1])),
            "delta_theta": float(np.max(np.abs(d))),
        }
        return Evaluation(fitness=f, errors=errors, extra={"sum": float(x.sum())})

    def identity(self) -> dict:
        """The parameters that set the fitness (checkpoints compare them)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.init}

    def describe(self, x: np.ndarray) -> dict:
        return {name: float(v) for name, v in zip(self.names, np.asarray(x), strict=True)}
