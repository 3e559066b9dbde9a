"""Stability along a load path: the critical load factor where the lowest
eigenvalue of the (symmetric part of the) reduced tangent passes zero."""

from __future__ import annotations

from dataclasses import replace

from studio.mechanics.model import FrameModel
from studio.mechanics.results import SolverError
from studio.mechanics.solver import Options, PathSolver


def critical_load_factor(model: FrameModel, lam_max: float = 1.0, rtol: float = 1e-6,
                         n_steps: int = 20, options: Options | None = None) -> float:
    """First load factor in (0, lam_max] at which the equilibrium path loses
    stability (Cholesky of the reduced tangent fails), bracketed by marching
    in n_steps equal steps and bisected to rtol * lam_max.

    The path is followed with the stability requirement off (load control
    stays on the fundamental path past the critical point). Raises
    SolverError if the path stays stable up to lam_max or cannot be followed.
    """
    opt = replace(options or Options(), require_stable=False, reject_reversal=False)
    ps = PathSolver(model, opt)
    lo_state = ps.save()
    dl = lam_max / n_steps
    lam = 0.0
    hi = None
    while lam < lam_max and hi is None:
        target = min(lam_max, lam + dl)
        ok, _ = ps.step(target)
        if not ok:
            ps.restore(lo_state)
            dl *= 0.5
            if dl < 1e-9 * lam_max:
                raise SolverError("path not followed", lam, ps.res)
            continue
        if ps.is_stable():
            lam = target
            lo_state = ps.save()
        else:
            hi = target
    if hi is None:
        raise SolverError("stable up to lam_max", lam, ps.res)
    lo = lam
    while hi - lo > rtol * lam_max:
        mid = 0.5 * (lo + hi)
        ps.restore(lo_state)
        ok, _ = ps.step(mid)
        if ok and ps.is_stable():
            lo = mid
            lo_state = ps.save()
        elif ok:
            hi = mid
        else:
            raise SolverError("path not followed during bisection", lo, ps.res)
    return 0.5 * (lo + hi)
