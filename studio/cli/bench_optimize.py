"""``studio bench optimize``: the AGA for a fixed budget.

Measures what a user waits for: wall time of a whole run (worker start-up
and JIT compilation included) and evaluations per second. Two named cases
(``--case``): ``hemisphere``, the paper's budget of 50 generations of 50 on
2 workers on the central hemisphere (the default), and ``framework``, the
8-ribbon caged framework of eq. 22 (semi-ellipsoid) with its per-ribbon
widths, 100 generations of 50 (issue 11), and ``arch``, the sliced arch of
eq. 25 (7 slices and a connector, 28 point and 10 width variables), 100
generations of 50 (issue 13 asks for it in 30 minutes on 2 workers).
``--save-best FILE`` writes the best design as a project file, so a
benchmark run is also a published result. ``--phases N`` first times N
evaluations of the initial population in this process, split into design
build, frame model, solve and errors, so the figures say what dominates an
evaluation. ``bench_cmd`` wires it in: ``add_arguments(parser)`` then
``run_bench(args)``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from studio.cli import UserError, check_output, write_json

#: the named cases: (surface, generations, width variables)
CASES = {"hemisphere": ("hemisphere", 50, False), "framework": ("ellipsoid", 100, True),
         "arch": ("arch", 100, True)}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``studio bench optimize``."""
    p.add_argument("--case", choices=sorted(CASES), default="hemisphere",
                   help="hemisphere: the central hemisphere, 50 x 50 (default); framework: "
                        "the 8-ribbon eq. 22 framework with widths, 50 x 100; arch: the "
                        "sliced arch of eq. 25 (7 slices + connector) with widths, 50 x 100")
    p.add_argument("--surface", default=None, help="preset or project file (default: the case's)")
    p.add_argument("--generations", type=int, default=None,
                   help="generations (default: the case's)")
    p.add_argument("--widths", action=argparse.BooleanOptionalAction, default=None,
                   help="width variables (default: the case's)")
    p.add_argument("--phases", type=int, default=0, metavar="N",
                   help="first time N evaluations in this process, split by phase")
    p.add_argument("--population", type=int, default=50, help="individuals (default 50)")
    p.add_argument("--workers", type=int, default=2, help="evaluation processes (default 2)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--method", choices=("aga", "cmaes"), default="aga",
                   help="search method (default aga, the paper's)")
    p.add_argument("--elements", type=int, default=None, help="beam elements per ribbon")
    p.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    p.add_argument("--save-best", metavar="PROJECT",
                   help="write the best design as a project file (studio solve PROJECT "
                   "re-solves it)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786", default=None,
                   help="then run the same problem on this Dask scheduler and report its "
                        "evaluations per second against the local pool's (docs/cluster.md)")
    p.add_argument("--batch", type=int, default=None, metavar="N",
                   help="with --scheduler: designs per Dask task (default 2)")


def run_bench(args: argparse.Namespace) -> int:
    """Run the benchmark; prints evaluations per second and wall time."""
    from studio.cli.optimize_cmd import ProgressLine, _load_central
    from studio.design.errors import DesignError
    from studio.optimize import AGASettings, RunState, run

    central = _load_central()
    get = lambda name, default: getattr(args, name, default)  # noqa: E731 - bench_cmd may omit some
    check_output(get("json", None), "--json")
    check_output(get("save_best", None), "--save-best")
    surface, generations, widths = CASES[get("case", "hemisphere")]
    surface = get("surface", None) or surface
    if get("generations", None) is not None:  # 0: the initial population only
        generations = get("generations", None)
    widths = widths if get("widths", None) is None else bool(get("widths", None))
    try:
        settings = AGASettings(
            population=get("population", 50),
            generations=generations,
            seed=get("seed", 1),
            workers=get("workers", 2),
            method=get("method", "aga"),
        )
        problem = central.build_problem(surface, widths, get("elements", None))
    except (ValueError, DesignError) as exc:
        raise UserError(str(exc)) from None
    phases = evaluation_phases(problem, get("phases", 0), settings.seed)
    if phases:
        print(_phases_line(phases), file=sys.stderr if get("json", None) == "-" else sys.stdout)

    progress = ProgressLine(sys.stderr)
    state = RunState(on_report=None if get("quiet", False) else progress)
    try:
        result = run(problem, settings, state)
    finally:
        progress.close()
    wall = result.wall_time
    last = result.history[-1] if result.history else None
    figures = {
        "benchmark": "optimize",
        "case": get("case", "hemisphere"),
        "surface": surface,
        "widths": widths,
        "elements": get("elements", None),
        "method": settings.method,
        "population": settings.population,
        "generations": settings.generations,
        "workers": settings.n_workers,
        "evaluations": result.evaluations,
        "failures": result.failures,
        "cache_hits": last.cache_hits if last else 0,
        "wall_time": wall,
        "evaluations_per_second": result.evaluations / wall if wall > 0 else None,
        "best_delta": result.best_fitness if result.best_evaluation.ok else None,
        "best_x": list(result.best_x),
        "best_x_names": list(problem.names),
        "cancelled": result.cancelled,
        # how much of the budget still searched: best and spread per generation
        "best_per_generation": [r.best for r in result.history],
        "diversity_per_generation": [r.diversity for r in result.history],
        "phases": phases,
    }
    per_s = figures["evaluations_per_second"] or 0.0
    summary = (
        f"optimize {figures['surface']} ({settings.method}): {settings.generations} generations x "
        f"{settings.population} on {settings.n_workers} workers: {result.evaluations} "
        f"evaluations ({result.failures} failed) in {wall:.1f} s = {per_s:.2f} evaluations/s; "
        f"best delta {100 * result.best_fitness:.3f} %"
    )
    json_out = get("json", None)
    save_best = get("save_best", None)
    if save_best is not None and result.best_evaluation.ok:
        doc = central.best_document(problem, result.best_x)
        write_json(save_best, doc.to_dict(), "bench", indent=2)
        figures["saved_best"] = save_best
    print(summary, file=sys.stderr if json_out == "-" else sys.stdout)
    if get("scheduler", None) is not None and not result.cancelled:
        from studio.optimize import cluster

        cluster.quiet_dask_logs()  # a lost scheduler is one line, not Dask's tracebacks
        state = RunState(on_report=None if get("quiet", False) else progress)
        try:
            figures["cluster"] = cluster.compare_with_local(
                problem, settings, result, get("scheduler", None), get("batch", None), state)
        finally:
            progress.close()
        print(cluster.comparison_line(figures["cluster"]),
              file=sys.stderr if json_out == "-" else sys.stdout)
    if json_out is not None:
        write_json(json_out, figures, "bench")
    return 130 if result.cancelled else 0


def evaluation_phases(problem, n: int, seed: int = 1) -> dict | None:
    """CPU seconds per evaluation by phase, over ``n`` random designs of the
    problem's box (repaired as the GA repairs them), timed in this process:
    ``design`` (variables to design), ``build`` (the strategy's build:
    centroid lines, frames, precursor, loads) and ``solve`` (the rest of an
    evaluation: frame model, co-rotational path, errors; measured as a whole
    simulation minus a repeated build, since the builds cache what they can
    per surface); None when n is 0. Designs that
    cannot be built or assembled count in ``refused``, with the time they
    took until they failed."""
    if n <= 0:
        return None
    import numpy as np

    from studio.assembly.simulate import SimulationError, simulate
    from studio.design.errors import DesignError
    from studio.design.strategy import strategy_of

    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    times = {"design": [], "build": [], "solve": []}
    refused = 0
    for _ in range(n):
        x = problem.repair(lo + (hi - lo) * rng.random(lo.size))
        t0 = time.process_time()
        try:
            design = problem.design_at(x)
            t1 = time.process_time()
            strategy_of(design).build(design, problem.surface)
            t2 = time.process_time()
            strategy_of(design).build(design, problem.surface)
            t_again = time.process_time() - t2
            t2 += t_again
            simulate(design, surface=problem.surface)
            t3 = time.process_time()
        except (DesignError, SimulationError):
            refused += 1
            continue
        times["design"].append(t1 - t0)
        times["build"].append(t2 - t_again - t1)
        times["solve"].append(max(0.0, (t3 - t2) - t_again))
    return {"evaluations": n, "refused": refused,
            **{k: (statistics.mean(v) if v else 0.0) for k, v in times.items()}}


def _phases_line(ph: dict) -> str:
    names = ("design", "build", "solve")
    total = sum(ph[k] for k in names) or 1.0
    parts = ", ".join(f"{k} {1e3 * ph[k]:.1f} ms ({100 * ph[k] / total:.0f} %)" for k in names)
    return (f"one evaluation ({ph['evaluations']} timed in this process, {ph['refused']} refused), "
            f"CPU: {parts}")
