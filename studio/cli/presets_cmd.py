"""``studio presets [--json [FILE]] [--names]``: the surfaces of the paper.

Lists every preset: name, equation number, strategy, size (the bounding box
of D and the height, mm) and the paper's reported error. ``--json`` writes
the list as JSON (to FILE, or stdout without one or with ``-``).
"""

from __future__ import annotations

import argparse

from studio.cli import UserError, write_json


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "presets",
        help="list the surfaces of the paper",
        description="List the preset surfaces of the paper (see docs/surfaces.md).",
    )
    p.add_argument(
        "--json",
        nargs="?",
        const="-",
        default=None,
        metavar="FILE",
        help="write JSON (to FILE, or stdout with no FILE or -)",
    )
    p.add_argument("--names", action="store_true", help="print the names only, one a line")


def _size(name: str) -> dict:
    import numpy as np

    from studio.geometry import load_preset

    surface = load_preset(name)
    y0, y1, z0, z1 = surface.domain.bounds
    X, _, _ = surface.grid(32)
    return {
        "y": [round(y0, 3), round(y1, 3)],
        "z": [round(z0, 3), round(z1, 3)],
        "height": round(float(np.nanmax(X)), 3),
    }


def run(args: argparse.Namespace) -> int:
    from studio.geometry import SurfaceError, list_presets

    try:
        infos = list_presets()
    except SurfaceError as exc:
        raise UserError(str(exc)) from exc
    if args.names:
        print("\n".join(i.name for i in infos))
        return 0
    rows = []
    for info in infos:
        try:
            size = _size(info.name)
        except SurfaceError as exc:
            raise UserError(f"preset {info.name}: {exc}") from exc
        rows.append(
            {
                "name": info.name,
                "title": info.title,
                "equation": info.equation,
                "equation_text": info.equation_text,
                "kind": info.kind,
                "strategy": info.strategy,
                "scale": info.scale,
                "size_mm": size,
                "paper_error": {"value": info.paper_error.value, "bound": info.paper_error.bound},
            }
        )
    if args.json is not None:
        write_json(args.json, rows, "presets", indent=2)
        return 0
    size_head = "size y x z x height, mm"
    head = f"{'name':<18} {'eq.':>4}  {'kind':<10} {'strategy':<8}  {size_head:<26}  paper"
    print(head)
    print("-" * len(head))
    for r, info in zip(rows, infos, strict=True):
        s = r["size_mm"]
        size = f"{s['y'][1] - s['y'][0]:.1f} x {s['z'][1] - s['z'][0]:.1f} x {s['height']:.1f}"
        print(
            f"{r['name']:<18} {r['equation']:>4}  {r['kind']:<10} {r['strategy']:<8}  "
            f"{size:<26}  {info.paper_error}"
        )
    return 0
