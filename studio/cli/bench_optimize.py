"""``studio bench optimize``: the AGA on the hemisphere for a fixed budget.

Measures what a user waits for: wall time of a whole run (worker start-up
and JIT compilation included) and evaluations per second. Default budget is
the paper's, 50 generations of 50 on 2 workers. ``bench_cmd`` wires it in:
``add_arguments(parser)`` then ``run_bench(args)``.
"""

from __future__ import annotations

import argparse
import sys

from studio.cli import UserError, check_output, write_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``studio bench optimize``."""
    p.add_argument("--surface", default="hemisphere", help="preset (default hemisphere)")
    p.add_argument("--generations", type=int, default=50, help="generations (default 50)")
    p.add_argument("--population", type=int, default=50, help="individuals (default 50)")
    p.add_argument("--workers", type=int, default=2, help="evaluation processes (default 2)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--method", choices=("aga", "cmaes"), default="aga",
                   help="search method (default aga, the paper's)")
    p.add_argument("--elements", type=int, default=None, help="beam elements per ribbon")
    p.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def run_bench(args: argparse.Namespace) -> int:
    """Run the benchmark; prints evaluations per second and wall time."""
    from studio.cli.optimize_cmd import ProgressLine, _load_central
    from studio.design.errors import DesignError
    from studio.optimize import AGASettings, RunState, run

    central = _load_central()
    get = lambda name, default: getattr(args, name, default)  # noqa: E731 - bench_cmd may omit some
    check_output(get("json", None), "--json")
    try:
        settings = AGASettings(
            population=get("population", 50),
            generations=get("generations", 50),
            seed=get("seed", 1),
            workers=get("workers", 2),
            method=get("method", "aga"),
        )
        problem = central.build_problem(get("surface", "hemisphere"), False, get("elements", None))
    except (ValueError, DesignError) as exc:
        raise UserError(str(exc)) from None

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
        "surface": get("surface", "hemisphere"),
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
        "cancelled": result.cancelled,
        # how much of the budget still searched: best and spread per generation
        "best_per_generation": [r.best for r in result.history],
        "diversity_per_generation": [r.diversity for r in result.history],
    }
    per_s = figures["evaluations_per_second"] or 0.0
    summary = (
        f"optimize {figures['surface']} ({settings.method}): {settings.generations} generations x "
        f"{settings.population} on {settings.n_workers} workers: {result.evaluations} "
        f"evaluations ({result.failures} failed) in {wall:.1f} s = {per_s:.2f} evaluations/s; "
        f"best delta {100 * result.best_fitness:.3f} %"
    )
    json_out = get("json", None)
    print(summary, file=sys.stderr if json_out == "-" else sys.stdout)
    if json_out is not None:
        write_json(json_out, figures, "bench")
    return 130 if result.cancelled else 0
