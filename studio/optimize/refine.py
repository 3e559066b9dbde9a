"""Optional local refinement of the GA's best design (scipy.optimize).

A GA finds the basin; a few dozen simplex (Nelder-Mead) or Powell steps
polish the last digits of δ̄ far cheaper than more generations would. The
search runs in the box; every trial point goes through ``problem.repair``, so
it never evaluates an invalid design, and evaluations are serial (each step
depends on the last).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize

from studio.optimize.problem import Evaluation, Problem
from studio.optimize.result import Refinement


class _Stop(Exception):
    """Raised inside the objective to end the search (budget or cancel)."""


def refine(
    problem: Problem,
    x0: tuple[float, ...],
    f0: float,
    evaluate: Callable[[tuple[float, ...]], Evaluation],
    method: str = "Nelder-Mead",
    budget: int = 60,
    cancelled: Callable[[], bool] = lambda: False,
) -> tuple[Refinement, tuple[float, ...], Evaluation | None]:
    """Local search from ``x0`` (fitness ``f0``) with at most ``budget`` evaluations.

    Returns the summary, the best repaired design found and its evaluation
    (None when nothing beat ``f0``). ``evaluate`` takes a repaired design
    tuple; it may answer from a cache (those count too, which keeps the
    budget honest).
    """
    lower = np.asarray(problem.lower, dtype=float)
    upper = np.asarray(problem.upper, dtype=float)
    span = upper - lower
    best: dict = {"f": f0, "x": tuple(x0), "ev": None}
    count = 0

    def objective(z: np.ndarray) -> float:
        nonlocal count
        if count >= budget or cancelled():
            raise _Stop
        x = tuple(float(v) for v in problem.repair(np.clip(z, lower, upper)))
        count += 1
        ev = evaluate(x)
        if ev.ok and ev.fitness < best["f"]:
            best.update(f=float(ev.fitness), x=x, ev=ev)
        return float(ev.fitness)

    start = np.asarray(x0, dtype=float)
    bounds = list(zip(lower, upper, strict=True))
    if method == "Nelder-Mead":
        # scipy's default simplex is 5 % of each coordinate, meaningless for a
        # coordinate near 0; use 5 % of the box instead, stepping inwards
        step = 0.05 * span * np.where(start + 0.05 * span <= upper, 1.0, -1.0)
        simplex = np.vstack(
            [start] + [start + np.eye(len(start))[i] * step[i] for i in range(len(start))]
        )
        options = {
            "initial_simplex": simplex,
            "maxfev": budget,
            "xatol": 1e-6 * span.max(),
            "fatol": 1e-7,
        }
    else:
        options = {"maxfev": budget, "xtol": 1e-6, "ftol": 1e-7}
    message = ""
    try:
        res = minimize(objective, start, method=method, bounds=bounds, options=options)
        message = str(res.message)
    except _Stop:
        message = "cancelled" if cancelled() else "evaluation budget reached"
    kept = best["ev"] is not None
    summary = Refinement(
        method=method,
        before=float(f0),
        after=float(best["f"]),
        evaluations=count,
        kept=kept,
        x_before=tuple(x0),
        x_after=best["x"],
        message=message,
    )
    return summary, best["x"], best["ev"]
