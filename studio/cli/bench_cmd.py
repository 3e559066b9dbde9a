"""``studio bench solve|optimize``: timings a user or the GA waits for.

``solve`` times the co-rotational solver on fixed analytic models (median
wall time over repeats, after a warm-up that compiles the numba kernels):
the tapered hemisphere ribbon (60 elements) from flat to assembled, a
warm-started re-solve after a 1 % design change, and the 50-element
clamped-clamped elastica to eps = 0.5. ``optimize`` is studio.cli.bench_optimize.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from studio.cli import UserError

#: target wall times (ms) from the solver's brief
TARGETS = {"hemisphere_60": 50.0, "warm_start_1pct": 10.0, "elastica_50": 100.0}


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks: solver timings, optimizer throughput")
    sub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    s = sub.add_parser("solve", help="solver wall times on the benchmark models")
    s.add_argument("--repeat", type=int, default=7, help="timed repeats per case (default 7)")
    s.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    from studio.cli import bench_optimize

    o = sub.add_parser("optimize", help="AGA throughput on the hemisphere")
    bench_optimize.add_arguments(o)


def _cases():
    from studio.mechanics.benchmarks import elastica, hemisphere_ribbon
    from studio.mechanics.solver import solve

    hemi = hemisphere_ribbon(60)
    # a 1 % change of the analytic ribbon (widths and end positions), standing in
    # for a dragged sample point until the design package provides that design
    moved = hemisphere_ribbon(60, width_scale=1.01, end_scale=1.01)
    base = solve(hemi)
    ela = elastica(50, 0.5)
    return {
        "hemisphere_60": ("tapered hemisphere ribbon, 60 elements, flat to assembled",
                          lambda: solve(hemi)),
        "warm_start_1pct": ("warm-started re-solve after a 1 % change (analytic ribbon: "
                            "widths and end positions +1 %, not a moved-point design)",
                            lambda: solve(moved, start=base)),
        "elastica_50": ("clamped-clamped elastica, 50 elements, to eps = 0.5",
                        lambda: solve(ela)),
    }


def run_solve(args: argparse.Namespace) -> dict:
    """Time every case; returns the figures (also printed unless --json -)."""
    if args.repeat < 1:
        raise UserError("--repeat must be at least 1")
    t0 = time.perf_counter()
    cases = _cases()
    for _, fn in cases.values():  # warm-up: numba compilation / cache load
        fn()
    warmup = time.perf_counter() - t0
    out = {"benchmark": "solve", "repeat": args.repeat, "warmup_s": warmup, "cases": {}}
    for key, (label, fn) in cases.items():
        times, cpu = [], []
        sol = None
        for _ in range(args.repeat):
            t = time.perf_counter()
            c = time.process_time()
            sol = fn()
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        med = 1000 * statistics.median(times)
        out["cases"][key] = {
            "description": label,
            "median_ms": med,
            "min_ms": 1000 * min(times),
            # CPU time of this process: less sensitive to other load on the machine
            "median_cpu_ms": 1000 * statistics.median(cpu),
            "target_ms": TARGETS[key],
            "steps": len(sol.path.load_factors),
            "newton_iterations": sol.path.total_iterations,
            "rejected_steps": sol.path.rejected_steps,
            "warm_start": sol.path.warm_start,
            "n_elements": sol.n_elements,
        }
    return out


def _print(out: dict) -> None:
    print(f"studio bench solve: median of {out['repeat']} runs "
          f"(warm-up incl. compilation {out['warmup_s']:.1f} s)")
    for key, c in out["cases"].items():
        flag = "ok" if c["median_ms"] <= c["target_ms"] else "over target"
        print(f"  {key:17s} {c['median_ms']:8.1f} ms  (min {c['min_ms']:.1f}, cpu "
              f"{c['median_cpu_ms']:.1f}, target "
              f"{c['target_ms']:.0f} ms, {flag})  {c['steps']} steps, "
              f"{c['newton_iterations']} Newton iterations")
        print(f"  {'':17s} {c['description']}")


def run(args: argparse.Namespace) -> int:
    if args.bench == "optimize":
        from studio.cli import bench_optimize

        return bench_optimize.run_bench(args)
    out = run_solve(args)
    if args.json is None:
        _print(out)
        return 0
    text = json.dumps(out, indent=1)
    if args.json == "-":
        sys.stdout.write(text + "\n")
    else:
        try:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            raise UserError(f"cannot write {args.json}: {exc.strerror or exc}") from None
        _print(out)
    return 0
