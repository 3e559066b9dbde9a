"""``studio bench build``: how long building a design takes (surface ->
target ribbons -> precursor -> end loads), in process CPU time.

Cases: central designs (the hemisphere's default; curved ones: the
hemisphere with its sample point at (5, -12.5), the paraboloid, sinusoid and
drum presets, and a typed expression surface, a Gaussian bump), each built
by ``build_central``; and the 8-ribbon caged framework of eq. 22
(``studio.design.document.load_source("ellipsoid")``), built by its
strategy. Before every build the memos a new design cannot reuse are
dropped (integrated centroid lines, checked ribbon layouts and their targets, rim points at
the design's angles), while the surface's own design-independent verdicts
(symmetry, mirrors) stay, as they do for the optimizer; the surface is
resolved once. The drag case moves one handle of the framework a little
further at every update and keeps the memos, as the studio's live drag does
(the moves themselves, the strategy's ``move_handle``, are made before).

``--baseline DIR`` also builds the central cases with the checkout in DIR
(e.g. a git archive of 87b1244) in a worker process (DIR first on
PYTHONPATH; only CentralDesign, resolve_surface and build_central, which
every checkout has), interleaved with ours build by build so that the
machine's load changes both alike, and prints the speed-ups of the medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from studio.cli.baseline import BaselineWorker

#: issue 14: a central design builds >= 5x faster than at 87b1244
BASELINE_TARGET = 5.0
#: issue 11: a framework drag (build, ~26 ms warm solve, errors) at >= 10 updates/s
FRAMEWORK_TARGET_MS = 60.0

#: the typed surface: a Gaussian bump of height 9 on a disc of radius ~16.7
BUMP = {"kind": "implicit", "F": "x - 12*exp(-(y^2 + z^2)/200) + 3", "side": "x > 0",
        "scale": 1.0}

#: central cases: name -> (surface, sample points or None, description)
CENTRAL = {
    "hemisphere": ("hemisphere", None, "hemisphere default design (studio design hemisphere)"),
    "hemisphere_point": ("hemisphere", ((5.0, -12.5),),
                         "hemisphere, sample point at (5, -12.5): an in-plane curved ribbon"),
    "paraboloid": ("paraboloid", None, "paraboloid preset, default design"),
    "sinusoid": ("sinusoid", None, "sinusoid preset, default design"),
    "drum": ("drum", None, "drum preset, default design"),
    "typed_bump": (BUMP, None, "typed expression surface x = 12 exp(-(y^2+z^2)/200) - 3"),
}
FRAMEWORK = "ellipsoid_framework"
DRAG = "ellipsoid_framework_drag"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``studio bench build``."""
    p.add_argument("--repeat", type=int, default=15, help="timed builds per case (default 15)")
    p.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")
    p.add_argument("--baseline", metavar="DIR",
                   help="also build the central cases with the checkout in DIR (e.g. a git "
                        "archive of 87b1244), interleaved, and print the speed-ups")


def _forget(surface) -> None:
    """Drop the memos that belong to a design, not to the surface."""
    from studio.design.surfaces import _memo

    memo = _memo(surface)
    for key in ("caged_lines", "caged_layouts", "caged_parts", "rim_points"):
        memo.pop(key, None)


def _cases(repeat: int) -> dict:
    from studio.design.central import CentralDesign
    from studio.design.document import load_source
    from studio.design.ribbons import build_central
    from studio.design.strategy import strategy_of
    from studio.design.surfaces import resolve_surface

    cases = {}
    for key, (spec, points, label) in CENTRAL.items():
        design = CentralDesign(surface=spec, points=points)
        surface = resolve_surface(spec)

        def build(design=design, surface=surface):
            _forget(surface)
            return build_central(design, surface)

        cases[key] = (label, build)
    framework = load_source("ellipsoid").design
    fsurface = resolve_surface(framework.surface)
    strategy = strategy_of(framework)

    def build_framework():
        _forget(fsurface)
        return strategy.build(framework, fsurface)

    cases[FRAMEWORK] = ("caged framework of eq. 22 (studio solve ellipsoid): 8 ribbons of "
                        "60 elements through one rigid joint", build_framework)
    # a drag: R2.B1 (and its mirror partners) moved by 0.1 % of the Y semi-axis
    # per update, the memos kept from the update before, as the studio does
    b1 = {h.name: h for h in strategy.handles(framework, fsurface)}["R2.B1"].position
    semi = float(abs(fsurface.rim_point(0.0)[0] - fsurface.domain.center[0]))
    moves = iter([strategy.move_handle(framework, fsurface, "R2.B1",
                                       (b1[0] + 1e-3 * semi * k, b1[1]))
                  for k in range(1, repeat + 2)])

    def drag_update():
        return strategy.build(next(moves), fsurface)

    cases[DRAG] = ("the framework rebuilt in a drag of R2.B1 (0.1 % of the Y semi-axis per "
                   "update; the unmoved ribbons' lines and checks reused)", drag_update)
    return cases


#: the baseline worker: builds one central case per request line, answers its
#: CPU time; it imports only what every checkout since 87b1244 has
_WORKER = r"""
import json, sys, time
from studio.design.central import CentralDesign
from studio.design.ribbons import build_central
from studio.design.surfaces import resolve_surface
cases = json.loads(sys.argv[1])
built = {}
for key, (spec, points) in cases.items():
    d = CentralDesign(surface=spec, points=None if points is None else tuple(map(tuple, points)))
    s = resolve_surface(spec)
    build_central(d, s)
    built[key] = (d, s)
print(json.dumps({"ready": sorted(built)}), flush=True)
for line in sys.stdin:
    key = line.strip()
    if not key:
        break
    d, s = built[key]
    c = time.process_time()
    b = build_central(d, s)
    cpu = time.process_time() - c
    print(json.dumps({"case": key, "cpu_s": cpu, "Ls": float(b.ribbons[0].target.Ls)}),
          flush=True)
"""


def _baseline(root: str) -> BaselineWorker:
    """The worker process building the central cases with another checkout."""
    cases = {k: (spec, points) for k, (spec, points, _) in CENTRAL.items()}
    return BaselineWorker(root, ["-c", _WORKER, json.dumps(cases)],
                          ": its checkout cannot build the central cases")


def run_build(args: argparse.Namespace) -> dict:
    """Time every case; returns the figures."""
    from studio.cli import UserError

    if not 1 <= args.repeat <= 1000:
        raise UserError(f"--repeat must be in [1, 1000], got {args.repeat}")
    if args.baseline and not (Path(args.baseline) / "studio" / "design" / "ribbons.py").is_file():
        raise UserError(f"--baseline: {args.baseline} holds no studio/design/ribbons.py")
    cases = _cases(args.repeat)
    for _, fn in cases.values():  # warm-up: imports, compiled expressions, surface verdicts
        fn()
    base = _baseline(args.baseline) if args.baseline else None
    cpu = {k: [] for k in cases}
    bcpu = {k: [] for k in CENTRAL}
    Ls, bLs = {}, {}
    try:
        for _ in range(args.repeat):
            for key, (_, fn) in cases.items():
                c = time.process_time()
                b = fn()
                cpu[key].append(time.process_time() - c)
                Ls[key] = float(b.ribbons[0].target.Ls)
                if base is not None and key in CENTRAL:
                    r = base.request(key)
                    bcpu[key].append(r["cpu_s"])
                    bLs[key] = r["Ls"]
    finally:
        if base is not None:
            base.close()
    out = {"benchmark": "build", "repeat": args.repeat, "cases": {}}
    for key, (label, _) in cases.items():
        c = out["cases"][key] = {
            "description": label,
            "median_cpu_ms": 1000 * statistics.median(cpu[key]),
            "min_cpu_ms": 1000 * min(cpu[key]),
        }
        if key in (FRAMEWORK, DRAG):
            c["target_ms"] = FRAMEWORK_TARGET_MS
        if bcpu.get(key):
            bm = 1000 * statistics.median(bcpu[key])
            c["baseline"] = {"median_cpu_ms": bm, "min_cpu_ms": 1000 * min(bcpu[key]),
                             "Ls_relative_difference": abs(bLs[key] - Ls[key]) / Ls[key]}
            c["speedup_cpu"] = bm / c["median_cpu_ms"]
            c["speedup_target"] = BASELINE_TARGET
    return out


def _print(out: dict) -> None:
    print(f"design build, CPU time, median of {out['repeat']} builds per case")
    for key, c in out["cases"].items():
        line = f"  {key:20s} {c['median_cpu_ms']:8.2f} ms  (min {c['min_cpu_ms']:.2f})"
        if "target_ms" in c:
            flag = "ok" if c["median_cpu_ms"] <= c["target_ms"] else "over target"
            line += f"  target {c['target_ms']:g} ms, {flag}"
        print(line)
        print(f"  {'':20s} {c['description']}")
        b = c.get("baseline")
        if b is not None:
            flag = "ok" if c["speedup_cpu"] >= c["speedup_target"] else "not reached"
            print(f"  {'':20s} baseline {b['median_cpu_ms']:.2f} ms (min {b['min_cpu_ms']:.2f}): "
                  f"speed-up {c['speedup_cpu']:.2f}x, target >= {c['speedup_target']:g}: "
                  f"{flag}; Ls agrees to {b['Ls_relative_difference']:.1e}")


def run(args: argparse.Namespace) -> int:
    """``studio bench build``: print the figures (and write them with --json)."""
    from studio.cli import check_output, write_json

    check_output(args.json, "--json")
    out = run_build(args)
    if args.json is None:
        _print(out)
        return 0
    write_json(args.json, out, "bench", indent=1)
    if args.json != "-":
        _print(out)
    return 0
