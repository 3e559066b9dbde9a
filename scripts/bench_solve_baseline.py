"""Worker of ``studio bench solve --baseline DIR``: solves the bench's models
with another checkout's solver (DIR first on PYTHONPATH, cwd DIR), so that
old and new are timed interleaved in one run on the same machine.

Run as a script by the bench, never imported by studio. It uses only what
every checkout since 87b1244 has (studio.mechanics.model.FrameModel,
Support and studio.mechanics.solver.solve), so the models are exactly the
ones the new code times: read from an .npz written by the bench
(allow_pickle=False). Protocol, one JSON object per line: the worker prints
{"ready": [...cases]} after a warm-up solve of every case, then answers each
case name read from stdin with {"case", "cpu_s", "wall_s", "steps",
"newton_iterations", "rejected_steps", "positions"}; an empty line ends it.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

FIELDS = ("nodes", "elements", "e1", "E", "G", "A", "I_weak", "I_strong", "J")
OPTIONAL = ("half_t", "half_w", "loads")


def _models(path: str) -> dict:
    from studio.mechanics.model import FrameModel, Support

    data = np.load(path, allow_pickle=False)
    names = [str(n) for n in data["cases"]]
    models = {}
    for name in names:
        kw = {f: data[f"{name}/{f}"] for f in FIELDS}
        for f in OPTIONAL:
            if f"{name}/{f}" in data:
                kw[f] = data[f"{name}/{f}"]
        sup = data[f"{name}/supports"]  # rows: node, displacement (3), rotation (3), dofs (6)
        kw["supports"] = tuple(
            Support(int(r[0]), r[1:4].copy(), r[4:7].copy(), tuple(bool(v) for v in r[7:13]))
            for r in sup)
        models[name] = FrameModel(**kw)
    return models


def main() -> int:
    from studio.mechanics.solver import solve

    models = _models(sys.argv[1])
    for m in models.values():  # numba compilation or cache load
        solve(m)
    print(json.dumps({"ready": sorted(models)}), flush=True)
    for line in sys.stdin:
        name = line.strip()
        if not name:
            break
        t = time.perf_counter()
        c = time.process_time()
        sol = solve(models[name])
        cpu = time.process_time() - c
        wall = time.perf_counter() - t
        print(json.dumps({
            "case": name, "cpu_s": cpu, "wall_s": wall, "steps": len(sol.path.load_factors),
            "newton_iterations": int(sum(sol.path.iterations)),
            "rejected_steps": sol.path.rejected_steps,
            "positions": sol.positions.tolist()}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
