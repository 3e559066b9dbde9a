"""The export report: a PNG figure (matplotlib, Agg canvas) and the wedge records.

The figure shows the target centroid lines against the assembled ones (each
ribbon's profile, X over the horizontal distance from O along it, and the top
view Z over Y; one colour per ribbon) when the document holds an assembled shape,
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


def arm_profile(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Signed horizontal distance from O along a ribbon (mm): negative on the
    arm before the sample nearest O, positive after it. A framework's ribbons
    run in different vertical planes; this unfolds each into its own profile
    (X over it), where a projection onto one plane would fold them together."""
    r = np.linalg.norm(points[:, 1:] - centre[1:], axis=1)
    k = int(np.argmin(r))
    return np.where(np.arange(len(points)) < k, -r, r)


def _colour(i: int) -> str:
    return f"C{i % 10}"


def write_figure(
    design: Design,
    precursor_contours: list[np.ndarray],
    thin_contours: list[np.ndarray] | None,
    pl: Placement,
    ws: WedgeSet,
    path: Path,
    notes: list[str] | None = None,
) -> Path:
    """Draw the report figure to ``path`` (PNG); ``notes`` are extra lines for
    the text panel (what the lab must know about the cut)."""
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(11, 8.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    (ax_side, ax_top), (ax_flat, ax_hist) = axes
    # one colour per ribbon in every panel, so a flat ribbon can be told to
    # its target: the ribbons of a framework differ (not copies of ribbon 0)
    for rib in design.ribbons:
        col = _colour(rib.index)
        lab = f"ribbon {rib.index}" if len(design.ribbons) <= 10 else None
        ax_side.plot(arm_profile(rib.target, design.centre), rib.target[:, 0], "-", color=col,
                     lw=1.0, label=lab)
        ax_top.plot(rib.target[:, 1], rib.target[:, 2], "-", color=col, lw=1.0)
        if rib.assembled is not None:
            a = rib.assembled
            ax_side.plot(arm_profile(a, design.centre), a[:, 0], "--", color=col, lw=1.0)
            ax_top.plot(a[:, 1], a[:, 2], "--", color=col, lw=1.0)
    style = [Line2D([], [], color="k", ls="-", lw=1.0, label="target")]
    if design.solved:
        style.append(Line2D([], [], color="k", ls="--", lw=1.0, label="assembled"))
    ax_side.set(title="profile of each ribbon", xlabel="distance from O along the ribbon, "
                "horizontal (mm)", ylabel="X (mm)")
    ax_top.set(title="top view", xlabel="Y (mm)", ylabel="Z (mm)")
    for ax in (ax_side, ax_top):
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    handles, _ = ax_side.get_legend_handles_labels()
    ax_side.legend(handles=style + handles, loc="lower center", fontsize=7,
                   ncol=min(5, len(style) + len(handles)))
    ax_top.legend(handles=style, loc="best", fontsize=8)

    for j, ring in enumerate(precursor_contours):
        r = np.vstack([ring, ring[:1]])
        ax_flat.plot(r[:, 0], r[:, 1], "b-", lw=0.8, label="thick layer" if j == 0 else None)
    for j, ring in enumerate(thin_contours or []):
        r = np.vstack([ring, ring[:1]])
        ax_flat.plot(r[:, 0], r[:, 1], "c:", lw=0.8, label="thin layer" if j == 0 else None)
    for rib in design.ribbons:
        ax_flat.plot(rib.centroid[:, 0], rib.centroid[:, 1], ":", color=_colour(rib.index),
                     lw=0.8)
    flagged = {(w.ribbon, w.end) for w in ws.wedges if w.flags}
    O = design.centre[1:]
    for s in pl.sites:
        if len(s.outline):
            r = np.vstack([s.outline, s.outline[:1]])
            bad = (s.ribbon, s.end) in flagged
            ax_flat.plot(r[:, 0], r[:, 1], "-", color="orange" if bad else "g", lw=0.8)
        # the site's name as the precursor engraves it, outside the site
        out = s.precursor_point - O
        out = out / np.linalg.norm(out) if np.linalg.norm(out) > 0 else np.array([1.0, 0.0])
        reach = float(np.max((s.outline - s.precursor_point) @ out)) if len(s.outline) else 0.0
        at = s.precursor_point + out * (max(reach, 0.0) + 2.0)
        ax_flat.text(at[0], at[1], f"{s.ribbon}{s.end}", fontsize=6, ha="center",
                     va="center", color=_colour(s.ribbon))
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
        for rib in design.ribbons:
            d = rib.errors.get("delta") if rib.errors else None
            if isinstance(d, (int, float)) and not isinstance(d, bool):
                lines.append(f"ribbon {rib.index}: delta {100 * d:.2f} %")
        lines.extend(notes or [])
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
