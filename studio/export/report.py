"""The export report: a PNG figure (matplotlib, Agg canvas) and the wedge records.

The figure shows the target centroid lines against the assembled ones (side
view X over Y, top view Z over Y) when the document holds an assembled shape,
the precursor outline with the bonding sites, and the convergence history when
the document comes from an optimization run.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

# The figure is drawn on its own Agg canvas, never through pyplot: no global
# backend switch, no GUI toolkit, safe in a GUI's worker thread or a process pool.
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from studio.design.fileio import atomic_write
from studio.export.document import Design
from studio.export.placement import Placement
from studio.export.wedges import WedgeSet


def _history_series(history: tuple[dict[str, Any], ...]) -> dict[str, np.ndarray]:
    """Objective curves of an optimization history; missing values (a generation
    where every design failed) are NaN gaps."""
    def num(v: Any) -> float:
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else np.nan

    out = {}
    for k in ("best", "gen_best", "mean"):
        v = np.array([num(h.get(k)) for h in history])
        if v.size and np.any(np.isfinite(v)):
            out[k] = v
    return out


def write_figure(
    design: Design,
    precursor_contours: list[np.ndarray],
    thin_contours: list[np.ndarray] | None,
    pl: Placement,
    ws: WedgeSet,
    path: Path,
) -> Path:
    """Draw the report figure to ``path`` (PNG)."""
    fig = Figure(figsize=(11, 8.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    (ax_side, ax_top), (ax_flat, ax_hist) = axes
    for i, rib in enumerate(design.ribbons):
        lab_t = "target" if i == 0 else None
        lab_a = "assembled" if i == 0 else None
        ax_side.plot(rib.target[:, 1], rib.target[:, 0], "k-", lw=1.0, label=lab_t)
        ax_top.plot(rib.target[:, 1], rib.target[:, 2], "k-", lw=1.0, label=lab_t)
        if rib.assembled is not None:
            a = rib.assembled
            ax_side.plot(a[:, 1], a[:, 0], "r--", lw=1.0, label=lab_a)
            ax_top.plot(a[:, 1], a[:, 2], "r--", lw=1.0, label=lab_a)
    ax_side.set(title="side view", xlabel="Y (mm)", ylabel="X (mm)")
    ax_top.set(title="top view", xlabel="Y (mm)", ylabel="Z (mm)")
    for ax in (ax_side, ax_top):
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)

    for j, ring in enumerate(precursor_contours):
        r = np.vstack([ring, ring[:1]])
        ax_flat.plot(r[:, 0], r[:, 1], "b-", lw=0.8, label="thick layer" if j == 0 else None)
    for j, ring in enumerate(thin_contours or []):
        r = np.vstack([ring, ring[:1]])
        ax_flat.plot(r[:, 0], r[:, 1], "c:", lw=0.8, label="thin layer" if j == 0 else None)
    flagged = {(w.ribbon, w.end) for w in ws.wedges if w.flags}
    for s in pl.sites:
        if len(s.outline):
            r = np.vstack([s.outline, s.outline[:1]])
            bad = (s.ribbon, s.end) in flagged
            ax_flat.plot(r[:, 0], r[:, 1], "-", color="orange" if bad else "g", lw=0.8)
    ax_flat.set(title="precursor and bonding sites (orange: flagged wedge)",
                xlabel="Y (mm)", ylabel="Z (mm)")
    ax_flat.set_aspect("equal", adjustable="datalim")
    ax_flat.legend(loc="best", fontsize=8)

    series = _history_series(design.history)
    if series:
        for k, v in series.items():
            ax_hist.plot(np.arange(len(v)), 100.0 * v, label=k)
        ax_hist.set(title="convergence", xlabel="generation", ylabel="objective (%)")
        ax_hist.legend(fontsize=8)
        ax_hist.grid(alpha=0.3)
    else:
        ax_hist.axis("off")
        lines = [design.name, pl.note]
        n_flag = sum(1 for w in ws.wedges if w.flags)
        lines.append(f"{len(ws.wedges)} wedges, {n_flag} flagged, lift {ws.lift:.2f} mm")
        if design.max_strain is not None:
            lines.append(f"max strain {100 * design.max_strain:.3f} %")
        errs = [f"{k} {100 * v:.2f} %" for k, v in design.errors.items()
                if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if errs:
            lines.append("errors: " + ", ".join(errs))
        ax_hist.text(0.0, 1.0, "\n".join(lines), va="top", fontsize=9, wrap=True)
    fig.suptitle(f"Buckle Studio export: {design.name}")
    fig.tight_layout()
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write(path, buf.getvalue(), "report figure")
    return path


def wedge_records(ws: WedgeSet, out_dir: Path) -> list[dict[str, Any]]:
    """Each wedge as a JSON record (deg for angles, mm for lengths)."""
    def deg(x: float | None) -> float | None:
        return None if x is None else float(np.degrees(x))

    def vec(v: np.ndarray | None) -> list[float] | None:
        return None if v is None else [float(x) for x in v]

    out = []
    for w in ws.wedges:
        f = ws.files.get(w.name)
        out.append({
            "name": w.name,
            "ribbon": w.ribbon,
            "end": w.end,
            "face_angle_deg": deg(w.face_angle),
            "face_normal": vec(w.normal),
            "end_point": vec(w.end_point),
            "width": w.width,
            "incline_deg": deg(w.incline),
            "axis": vec(w.axis),
            "twist_deg": deg(w.twist),
            "rotation": vec(w.rotation),
            "volume": float(w.mesh.volume),
            "flags": list(w.flags),
            "file": None if f is None else str(Path(f).relative_to(out_dir)),
        })
    return out
