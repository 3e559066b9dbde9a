"""``studio bench solve|optimize``: timings a user or the GA waits for.

``solve`` times the co-rotational solver (median wall time over repeats,
after a warm-up that compiles the numba kernels): the hemisphere's default
design (``studio design hemisphere``, 60 elements) from flat to assembled; a
warm-started re-solve after moving its sample point by 1 % of r, the solver
alone and the whole update a drag waits for (design build, transfer, solve,
errors); the 50-element clamped-clamped elastica to eps = 0.5; the
analytic tapered ribbon of the mechanics tests, which is exactly symmetric
(round-off asymmetry of a real design costs the path a few cut-back steps);
the 8-ribbon caged framework of eq. 22 and the sliced arch of eq. 25 (7
slices and a connector), each cold and warm after a 1 % move (the caged
framework's targets are ratios within the run, RATIOS; the arch's figures
are reported, issue 13); and curved designs (the
published paraboloid and sinusoid optima, the hemisphere with its sample
point at (5, -12.5)). ``--baseline DIR`` solves the same cold models with
another checkout's solver (scripts/bench_solve_baseline.py, DIR first on
PYTHONPATH) interleaved with ours, and prints the speed-ups in CPU time
(BASELINE_RATIOS: issue 14's targets against commit 87b1244).
``optimize`` is studio.cli.bench_optimize.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from studio.cli import UserError, write_json
from studio.cli.baseline import BaselineWorker

#: target wall times (ms) from the solver's brief
TARGETS = {"hemisphere_60": 50.0, "warm_start_1pct": 10.0, "drag_update_1pct": 100.0,
           "elastica_50": 100.0, "hemisphere_60_analytic": 50.0,
           # issue 11's targets are ratios within one run (see RATIOS); these
           # wall times are what 6x and 1/10 of them give on a 50 ms hemisphere
           "ellipsoid_framework": 300.0, "ellipsoid_framework_warm_1pct": 30.0,
           # the curved designs have only baseline targets (BASELINE_RATIOS)
           "paraboloid_best": None, "sinusoid_best": None, "hemisphere_point": None,
           # issue 13 asks for the sliced arch's figures, with no target
           "arch_framework": None, "arch_framework_warm_1pct": None}
#: (case, reference case, largest ratio): targets that hold on any machine
RATIOS = (("ellipsoid_framework", "hemisphere_60", 6.0),
          ("ellipsoid_framework_warm_1pct", "ellipsoid_framework", 0.1))
#: --baseline: (case, smallest speed-up in median CPU time against the baseline)
BASELINE_RATIOS = {"hemisphere_60": 4.0, "paraboloid_best": 3.0, "sinusoid_best": 3.0,
                   "hemisphere_point": 3.0, "hemisphere_60_analytic": None,
                   "elastica_50": None}
#: the worker that runs the baseline's solver
WORKER = Path(__file__).resolve().parents[2] / "scripts" / "bench_solve_baseline.py"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks: solver timings, optimizer throughput")
    sub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    s = sub.add_parser("solve", help="solver wall times on the benchmark models")
    s.add_argument("--repeat", type=int, default=7, help="timed repeats per case (default 7)")
    s.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    s.add_argument("--baseline", metavar="DIR",
                   help="also solve the cold cases with the checkout in DIR (e.g. a git "
                        "archive of 87b1244), interleaved, and print the speed-ups")
    from studio.cli import bench_optimize

    o = sub.add_parser("optimize", help="AGA throughput on the hemisphere")
    bench_optimize.add_arguments(o)
    from studio.cli import bench_build

    bench_build.add_arguments(sub.add_parser("build", help="design build CPU times"))
    from studio.cli import bench_live

    bench_live.add_arguments(sub.add_parser(
        "live", help="a scripted drag in the real studio: update rate, latency, fallbacks"))


def _cases():
    import dataclasses

    from studio.assembly.frame import ribbon_model
    from studio.assembly.simulate import simulate
    from studio.assembly.warm import transfer
    from studio.design.central import CentralDesign, half_points
    from studio.design.document import read_project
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
    # the sliced arch of eq. 25 (7 slices and a connector, Sec. 3), cold, and
    # warm after moving one slice's inner sample point by 1 % of the domain
    adesign = load_source("arch").design
    asurface = resolve_surface("arch")
    astrat = strategy_of(adesign)
    abase = simulate(adesign, surface=asurface)
    b = {h.name: h for h in astrat.handles(adesign, asurface)}["S2.B1"].position
    y0, y1, z0, z1 = asurface.domain.bounds
    half = 0.5 * max(y1 - y0, z1 - z0)
    amoved = astrat.move_handle(adesign, asurface, "S2.B1", (b[0], b[1] + 0.01 * half))
    amodel, _ = framework_model(astrat.build(amoved, asurface), amoved.material)
    best = Path(__file__).resolve().parents[2] / "results" / "best"
    para = simulate(read_project(best / "paraboloid.project.json")).model
    sinus = simulate(read_project(best / "sinusoid.project.json")).model
    point = simulate(CentralDesign(surface="hemisphere", points=((5.0, -12.5),)),
                     surface=surface).model
    return {
        "hemisphere_60": ("hemisphere default design (studio design hemisphere), 60 elements, "
                          "flat to assembled", lambda: solve(base.model), base.model),
        "warm_start_1pct": ("warm-started re-solve after moving A by 1 % of r (solver only)",
                            lambda: solve(moved_model, start=moved_start), None),
        "drag_update_1pct": ("the same move as a drag update: design build, transfer, solve, "
                             "errors", lambda: simulate(moved, surface=surface, start=base), None),
        "elastica_50": ("clamped-clamped elastica, 50 elements, to eps = 0.5",
                        lambda: solve(ela), ela),
        "hemisphere_60_analytic": ("analytic tapered ribbon of the tests (exactly symmetric)",
                                   lambda: solve(hemi), hemi),
        "paraboloid_best": ("the published paraboloid optimum (results/best/paraboloid), "
                            "flat to assembled", lambda: solve(para), para),
        "sinusoid_best": ("the published sinusoid optimum (results/best/sinusoid), flat to "
                          "assembled", lambda: solve(sinus), sinus),
        "hemisphere_point": ("studio design hemisphere --point 5,-12.5, flat to assembled",
                             lambda: solve(point), point),
        "ellipsoid_framework": ("caged framework of eq. 22 (studio solve ellipsoid): 8 ribbons "
                                "of 60 elements through one rigid joint, flat to assembled",
                                lambda: solve(cbase.model), cbase.model),
        "ellipsoid_framework_warm_1pct": ("the framework re-solved after moving R2.B1 (and its "
                                          "mirror partners) by 1 % of the Y semi-axis",
                                          lambda: solve(cmodel, start=cbase.solution), None),
        "arch_framework": ("sliced framework of eq. 25 (studio solve arch): 7 slices and a "
                           "connector of 60 elements, joined rigidly, flat to assembled",
                           lambda: solve(abase.model), abase.model),
        "arch_framework_warm_1pct": ("the arch re-solved after moving S2.B1 (and its mirror "
                                     "partners) by 1 % of the domain's half size",
                                     lambda: solve(amodel, start=abase.solution), None),
    }


#: the FrameModel fields every checkout since 87b1244 has (the worker's)
_FIELDS = ("nodes", "elements", "e1", "E", "G", "A", "I_weak", "I_strong", "J")
_OPTIONAL = ("half_t", "half_w", "loads")


def _write_models(path: Path, models: dict) -> list[str]:
    """The models as plain arrays for the baseline worker (no pickle); the
    names written. A model with a stated imperfection (bias) is left out:
    the baseline's FrameModel has no such field."""
    arrays = {}
    names = []
    for name, m in models.items():
        if getattr(m, "bias", None) is not None:
            continue
        n = m.nodes.shape[0]
        M = m.elements.shape[0]
        for f in _FIELDS:
            v = np.asarray(getattr(m, f), dtype=np.int64 if f == "elements" else float)
            if f == "e1":
                v = np.broadcast_to(v, (M, 3))
            elif f not in ("nodes", "elements"):
                v = np.broadcast_to(v, (M,))
            arrays[f"{name}/{f}"] = np.ascontiguousarray(v)
        for f in _OPTIONAL:
            v = getattr(m, f)
            if v is not None:
                arrays[f"{name}/{f}"] = np.ascontiguousarray(
                    np.broadcast_to(np.asarray(v, dtype=float), (n, 6) if f == "loads" else (M,)))
        arrays[f"{name}/supports"] = np.array(
            [[s.node, *np.asarray(s.displacement, dtype=float).reshape(3),
              *np.asarray(s.rotation, dtype=float).reshape(3), *map(float, s.dofs)]
             for s in m.supports], dtype=float).reshape(-1, 13)
        names.append(name)
    np.savez(path, cases=np.array(names), **arrays)
    return names


class _Baseline(BaselineWorker):
    """The baseline worker process: one solve per request, interleaved with ours."""

    def __init__(self, root: str, models: dict, tmp: Path):
        npz = tmp / "models.npz"
        self.cases = _write_models(npz, models)
        super().__init__(root, [str(WORKER), str(npz)])


def run_solve(args: argparse.Namespace) -> dict:
    """Time every case; returns the figures (also printed unless --json -)."""
    if not 1 <= args.repeat <= 1000:
        raise UserError(f"--repeat must be in [1, 1000], got {args.repeat}")
    if args.baseline and not (Path(args.baseline) / "studio" / "mechanics" / "solver.py").is_file():
        raise UserError(f"--baseline: {args.baseline} holds no studio/mechanics/solver.py")
    t0 = time.perf_counter()
    cases = _cases()
    for _, fn, _ in cases.values():  # warm-up: numba compilation / cache load
        fn()
    with tempfile.TemporaryDirectory() as tmp:
        base = None
        if args.baseline:
            models = {k: m for k, (_, _, m) in cases.items()
                      if m is not None and k in BASELINE_RATIOS}
            base = _Baseline(args.baseline, models, Path(tmp))
        try:
            out = _time_cases(cases, args.repeat, base)
        finally:
            if base is not None:
                base.close()
    out["warmup_s"] = time.perf_counter() - t0 - out.pop("timed_s")
    return out


def _time_cases(cases: dict, repeat: int, base: _Baseline | None) -> dict:
    """Each repeat times every case once, ours then the baseline's (interleaved:
    the machine's load changes both alike)."""
    t0 = time.perf_counter()
    times = {k: [] for k in cases}
    cpu = {k: [] for k in cases}
    bcpu = {k: [] for k in cases}
    sols, bres = {}, {}
    for _ in range(repeat):
        for key, (_, fn, _) in cases.items():
            t = time.perf_counter()
            c = time.process_time()
            sol = fn()
            sols[key] = getattr(sol, "solution", sol)  # a Simulation carries its Solution
            times[key].append(time.perf_counter() - t)
            cpu[key].append(time.process_time() - c)
            if base is not None and key in base.cases:
                bres[key] = base.request(key)
                bcpu[key].append(bres[key]["cpu_s"])
    out = {"benchmark": "solve", "repeat": repeat, "cases": {}}
    for key, (label, _, _) in cases.items():
        sol = sols[key]
        steps = len(sol.path.load_factors)
        out["cases"][key] = c = {
            "description": label,
            "median_ms": 1000 * statistics.median(times[key]),
            "min_ms": 1000 * min(times[key]),
            # CPU time of this process: less sensitive to other load on the machine
            "median_cpu_ms": 1000 * statistics.median(cpu[key]),
            "min_cpu_ms": 1000 * min(cpu[key]),
            "target_ms": TARGETS[key],
            "steps": steps,
            "newton_iterations": sol.path.total_iterations,
            "iterations_per_step": sol.path.total_iterations / max(steps, 1),
            # what an iteration count does not show: assemblies for the
            # stability tests, rejected steps and the final state
            "tangent_assemblies": sol.path.tangents,
            "rejected_steps": sol.path.rejected_steps,
            "warm_start": sol.path.warm_start,
            "n_elements": sol.n_elements,
        }
        if key in bres:
            b = bres[key]
            c["baseline"] = {
                "median_cpu_ms": 1000 * statistics.median(bcpu[key]),
                "min_cpu_ms": 1000 * min(bcpu[key]),
                "steps": b["steps"], "newton_iterations": b["newton_iterations"],
                "rejected_steps": b["rejected_steps"],
                # the same model solved by both: their states must agree
                "max_position_difference_mm": float(
                    np.abs(np.asarray(b["positions"]) - sol.positions).max()),
            }
            c["speedup_cpu"] = c["baseline"]["median_cpu_ms"] / c["median_cpu_ms"]
            c["speedup_target"] = BASELINE_RATIOS[key]
    out["ratios"] = [
        {"case": a, "reference": b, "ratio": out["cases"][a]["median_ms"]
         / out["cases"][b]["median_ms"], "ratio_cpu": out["cases"][a]["median_cpu_ms"]
         / out["cases"][b]["median_cpu_ms"], "ratio_cpu_min": out["cases"][a]["min_cpu_ms"]
         / out["cases"][b]["min_cpu_ms"], "target": r}
        for a, b, r in RATIOS
    ]
    out["timed_s"] = time.perf_counter() - t0
    return out


def _print(out: dict) -> None:
    print(f"studio bench solve: median of {out['repeat']} runs "
          f"(warm-up incl. compilation {out['warmup_s']:.1f} s)")
    for key, c in out["cases"].items():
        if c["target_ms"] is None:
            tgt = "no wall-time target"
        else:
            flag = "ok" if c["median_ms"] <= c["target_ms"] else "over target"
            tgt = f"target {c['target_ms']:.0f} ms, {flag}"
        print(f"  {key:17s} {c['median_ms']:8.1f} ms  (min {c['min_ms']:.1f}, cpu "
              f"{c['median_cpu_ms']:.1f}, min {c['min_cpu_ms']:.1f}, {tgt})  {c['steps']} steps, "
              f"{c['newton_iterations']} Newton iterations "
              f"({c['iterations_per_step']:.2f} per step), {c['rejected_steps']} rejected, "
              f"{c['tangent_assemblies']} tangents")
        print(f"  {'':17s} {c['description']}")
        b = c.get("baseline")
        if b is not None:
            t = c["speedup_target"]
            flag = "" if t is None else (f", target >= {t:g}: "
                                         + ("ok" if c["speedup_cpu"] >= t else "not reached"))
            print(f"  {'':17s} baseline cpu {b['median_cpu_ms']:.1f} ms, {b['steps']} steps, "
                  f"{b['newton_iterations']} iterations, {b['rejected_steps']} rejected: "
                  f"speed-up {c['speedup_cpu']:.2f}x{flag}; states agree to "
                  f"{b['max_position_difference_mm']:.1e} mm")
    for r in out.get("ratios", []):
        flag = "ok" if r["ratio"] <= r["target"] else "over target"
        print(f"  {r['case']} / {r['reference']} = {r['ratio']:.3f} (cpu median "
              f"{r['ratio_cpu']:.3f}, min {r['ratio_cpu_min']:.3f}; target <= {r['target']:g}, "
              f"{flag})")


def run(args: argparse.Namespace) -> int:
    if args.bench == "optimize":
        from studio.cli import bench_optimize

        return bench_optimize.run_bench(args)
    if args.bench == "build":
        from studio.cli import bench_build

        return bench_build.run(args)
    if args.bench == "live":
        from studio.cli import bench_live

        return bench_live.run(args)
    out = run_solve(args)
    if args.json is None:
        _print(out)
        return 0
    write_json(args.json, out, "bench", indent=1)
    if args.json != "-":
        _print(out)
    return 0
