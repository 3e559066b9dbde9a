"""``studio bench solve|optimize``: timings a user or the GA waits for.

``solve`` times the co-rotational solver (median wall time over repeats,
after a warm-up that compiles the numba kernels): the hemisphere's default
design (``studio design hemisphere``, 60 elements) from flat to assembled; a
warm-started re-solve after moving its sample point by 1 % of r, the solver
alone and the whole update a drag waits for (design build, transfer, solve,
errors); the 50-element clamped-clamped elastica to eps = 0.5; the
analytic tapered ribbon of the mechanics tests, which is exactly symmetric
(round-off asymmetry of a real design costs the path a few cut-back steps);
and the 8-ribbon caged framework of eq. 22, cold and warm after a 1 % move,
whose targets are ratios within the run (RATIOS).
``optimize`` is studio.cli.bench_optimize.
"""

from __future__ import annotations

import argparse
import statistics
import time

from studio.cli import UserError, write_json

#: target wall times (ms) from the solver's brief
TARGETS = {"hemisphere_60": 50.0, "warm_start_1pct": 10.0, "drag_update_1pct": 100.0,
           "elastica_50": 100.0, "hemisphere_60_analytic": 50.0,
           # issue 11's targets are ratios within one run (see RATIOS); these
           # wall times are what 6x and 1/10 of them give on a 50 ms hemisphere
           "ellipsoid_framework": 300.0, "ellipsoid_framework_warm_1pct": 30.0}
#: (case, reference case, largest ratio): targets that hold on any machine
RATIOS = (("ellipsoid_framework", "hemisphere_60", 6.0),
          ("ellipsoid_framework_warm_1pct", "ellipsoid_framework", 0.1))


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks: solver timings, optimizer throughput")
    sub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    s = sub.add_parser("solve", help="solver wall times on the benchmark models")
    s.add_argument("--repeat", type=int, default=7, help="timed repeats per case (default 7)")
    s.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    from studio.cli import bench_optimize

    o = sub.add_parser("optimize", help="AGA throughput on the hemisphere")
    bench_optimize.add_arguments(o)
    from studio.cli import bench_build

    bench_build.add_arguments(sub.add_parser("build", help="design build CPU times"))


def _cases():
    import dataclasses

    from studio.assembly.frame import ribbon_model
    from studio.assembly.simulate import simulate
    from studio.assembly.warm import transfer
    from studio.design.central import CentralDesign, half_points
    from studio.design.ribbons import build_central
    from studio.design.surfaces import resolve_surface
    from studio.mechanics.benchmarks import elastica, hemisphere_ribbon
    from studio.mechanics.solver import solve

    surface = resolve_surface("hemisphere")
    design = CentralDesign(surface="hemisphere")
    base = simulate(design, surface=surface)
    (y, z), = half_points(design, surface)
    r = float(surface.rim_point(0.0)[0])
    moved = dataclasses.replace(design, points=((y + 0.01 * r, z),))
    moved_model = ribbon_model(build_central(moved, surface).ribbons[0], moved.material)
    moved_start = transfer(base.solution, base.model, moved_model)
    ela = elastica(50, 0.5)
    hemi = hemisphere_ribbon(60)
    # the 8-ribbon caged framework of eq. 22 (semi-ellipsoid) at the default
    # mesh, and a warm start after moving one sample point by 1 % of its semi-axis
    from studio.assembly.framework import framework_model
    from studio.design.document import load_source
    from studio.design.strategy import strategy_of

    cdesign = load_source("ellipsoid").design
    csurface = resolve_surface("ellipsoid")
    cstrat = strategy_of(cdesign)
    cbase = simulate(cdesign, surface=csurface)
    b1 = {h.name: h for h in cstrat.handles(cdesign, csurface)}["R2.B1"].position
    semi = float(abs(csurface.rim_point(0.0)[0] - csurface.domain.center[0]))
    cmoved = cstrat.move_handle(cdesign, csurface, "R2.B1", (b1[0] + 0.01 * semi, b1[1]))
    cmodel, _ = framework_model(cstrat.build(cmoved, csurface), cmoved.material)
    return {
        "hemisphere_60": ("hemisphere default design (studio design hemisphere), 60 elements, "
                          "flat to assembled", lambda: solve(base.model)),
        "warm_start_1pct": ("warm-started re-solve after moving A by 1 % of r (solver only)",
                            lambda: solve(moved_model, start=moved_start)),
        "drag_update_1pct": ("the same move as a drag update: design build, transfer, solve, "
                             "errors", lambda: simulate(moved, surface=surface, start=base)),
        "elastica_50": ("clamped-clamped elastica, 50 elements, to eps = 0.5",
                        lambda: solve(ela)),
        "hemisphere_60_analytic": ("analytic tapered ribbon of the tests (exactly symmetric)",
                                   lambda: solve(hemi)),
        "ellipsoid_framework": ("caged framework of eq. 22 (studio solve ellipsoid): 8 ribbons "
                                "of 60 elements through one rigid joint, flat to assembled",
                                lambda: solve(cbase.model)),
        "ellipsoid_framework_warm_1pct": ("the framework re-solved after moving R2.B1 (and its "
                                          "mirror partners) by 1 % of the Y semi-axis",
                                          lambda: solve(cmodel, start=cbase.solution)),
    }


def run_solve(args: argparse.Namespace) -> dict:
    """Time every case; returns the figures (also printed unless --json -)."""
    if not 1 <= args.repeat <= 1000:
        raise UserError(f"--repeat must be in [1, 1000], got {args.repeat}")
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
            sol = getattr(sol, "solution", sol)  # a Simulation carries its Solution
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
    out["ratios"] = [
        {"case": a, "reference": b, "ratio": out["cases"][a]["median_ms"]
         / out["cases"][b]["median_ms"], "target": r}
        for a, b, r in RATIOS
    ]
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
    for r in out.get("ratios", []):
        flag = "ok" if r["ratio"] <= r["target"] else "over target"
        print(f"  {r['case']} / {r['reference']} = {r['ratio']:.3f} (target <= "
              f"{r['target']:g}, {flag})")


def run(args: argparse.Namespace) -> int:
    if args.bench == "optimize":
        from studio.cli import bench_optimize

        return bench_optimize.run_bench(args)
    if args.bench == "build":
        from studio.cli import bench_build

        return bench_build.run(args)
    out = run_solve(args)
    if args.json is None:
        _print(out)
        return 0
    write_json(args.json, out, "bench", indent=1)
    if args.json != "-":
        _print(out)
    return 0
