"""Writing drawings to DXF (ezdxf), mm, drawing x = Y and y = Z (the precursor
seen from above, +X towards the viewer).

Closed contours go out as closed LWPOLYLINEs, or, for FE importers and cutter
software that want nothing else, as LINE and ARC entities chained end to end
into closed loops (arcs fitted to runs of vertices within a quarter of the
chord tolerance, collinear runs merged into one line). An arc through the
vertices of a polyline that follows a smooth edge within tol stays within tol
of that edge too: it bows outwards between vertices, as the edge does.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import ezdxf
import numpy as np

from studio.design.fileio import atomic_write
from studio.export.curves import CHORD_TOL

#: layer name -> (ACI colour, description written into the layer table)
LAYERS: dict[str, tuple[int, str]] = {
    "CUT_THICK": (1, "thick layer cut (reduced widths w')"),
    "CUT_THIN": (5, "thin sandwich layer cut (full widths w)"),
    "BONDING": (3, "clamped end regions bonded to the wedges"),
    "ENGRAVE": (6, "ribbon numbers, 10 mm scale bar, design name"),
    "CENTROID": (8, "flat centroid lines, reference only: do not cut"),
    "SITES": (4, "bonding sites on the pre-stretched substrate"),
    "PRECURSOR": (8, "precursor outline, reference only"),
}


@dataclass(frozen=True)
class Text:
    layer: str
    text: str
    insert: tuple[float, float]  # mm, left baseline
    height: float = 2.5  # mm


@dataclass
class Drawing:
    """Plain 2D geometry by layer, mm."""

    loops: dict[str, list[np.ndarray]] = field(default_factory=dict)  # closed rings (k, 2)
    paths: dict[str, list[np.ndarray]] = field(default_factory=dict)  # open polylines
    texts: list[Text] = field(default_factory=list)
    _segments: dict = field(default_factory=dict, repr=False)

    def segments(self, layer: str, i: int, tol: float) -> list[Segment]:
        """Loop i of a layer as LINE/ARC segments, fitted once per drawing."""
        key = (layer, i, tol)
        if key not in self._segments:
            self._segments[key] = lines_and_arcs(self.loops[layer][i], tol)
        return self._segments[key]

    def add_loop(self, layer: str, ring: np.ndarray) -> None:
        self.loops.setdefault(layer, []).append(np.asarray(ring, dtype=float))

    def add_path(self, layer: str, path: np.ndarray) -> None:
        self.paths.setdefault(layer, []).append(np.asarray(path, dtype=float))

    def bounds(self, layers: list[str] | None = None) -> tuple[float, float, float, float]:
        pts = [r for k, v in self.loops.items() if layers is None or k in layers for r in v]
        pts += [p for k, v in self.paths.items() if layers is None or k in layers for p in v]
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


# ---------------------------------------------------------------- lines and arcs


@dataclass(frozen=True)
class Segment:
    """A LINE (centre is None) or an ARC from ``start`` to ``end``."""

    start: np.ndarray
    end: np.ndarray
    centre: np.ndarray | None = None
    radius: float = 0.0
    ccw: bool = True


def _circle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float] | None:
    d = 2.0 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    scale = max(np.linalg.norm(b - a), np.linalg.norm(c - a)) ** 2
    if abs(d) < 1e-12 * scale:
        return None
    sa, sb, sc = a @ a, b @ b, c @ c
    ux = (sa * (b[1] - c[1]) + sb * (c[1] - a[1]) + sc * (a[1] - b[1])) / d
    uy = (sa * (c[0] - b[0]) + sb * (a[0] - c[0]) + sc * (b[0] - a[0])) / d
    centre = np.array([ux, uy])
    return centre, float(np.linalg.norm(a - centre))


def _line_fits(pts: np.ndarray, eps: float) -> bool:
    a, b = pts[0], pts[-1]
    d = b - a
    L = np.linalg.norm(d)
    if L == 0:
        return False
    n = np.array([-d[1], d[0]]) / L
    return bool(np.all(np.abs((pts - a) @ n) <= eps))


def _arc_fits(pts: np.ndarray, eps: float) -> tuple[np.ndarray, float, bool] | None:
    fit = _circle(pts[0], pts[len(pts) // 2], pts[-1])
    if fit is None:
        return None
    centre, r = fit
    if r > 1e5:
        return None
    if np.any(np.abs(np.linalg.norm(pts - centre, axis=1) - r) > eps):
        return None
    ang = np.unwrap(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
    step = np.diff(ang)
    if not (np.all(step > 0) or np.all(step < 0)) or abs(ang[-1] - ang[0]) > np.pi:
        return None
    # between vertices the arc bows off the polyline by each chord's sagitta:
    # within the chord tolerance (4 eps) it follows the edge as the polyline
    # does; beyond it the run is a corner (an end cap), not an arc
    if r * (1 - np.cos(0.5 * np.max(np.abs(step)))) > 4.0 * eps:
        return None
    return centre, r, bool(step[0] > 0)


def lines_and_arcs(ring: np.ndarray, tol: float = CHORD_TOL) -> list[Segment]:
    """A closed ring as LINE/ARC segments, each segment's end the next one's start."""
    pts = np.vstack([ring, ring[:1]])
    eps = 0.25 * tol
    segs: list[Segment] = []
    i, n = 0, len(pts) - 1
    while i < n:
        # longest run from i that one line fits, else the longest one arc fits
        j = i + 1
        while j + 1 <= n and _line_fits(pts[i : j + 2], eps):
            j += 1
        best = Segment(pts[i], pts[j])
        # gallop then bisect for the longest run one arc fits (a run that fits
        # has sub-runs that fit, so the longest is found in log steps)
        arc_end, arc = None, None
        lo, step = i + 1, 1
        hi = None
        while True:
            k = min(i + 1 + step, n)
            fit = _arc_fits(pts[i : k + 1], eps) if k >= i + 2 else None
            if fit is None:
                hi = k
                break
            arc_end, arc, lo = k, fit, k
            if k == n:
                break
            step *= 2
        if hi is not None:
            while hi - lo > 1:
                mid = (lo + hi) // 2
                fit = _arc_fits(pts[i : mid + 1], eps) if mid >= i + 2 else None
                if fit is None:
                    hi = mid
                else:
                    arc_end, arc, lo = mid, fit, mid
        if arc is not None and arc_end is not None and arc_end > j:
            centre, r, ccw = arc
            best = Segment(pts[i], pts[arc_end], centre, r, ccw)
            j = arc_end
        segs.append(best)
        i = j
    return segs


# ---------------------------------------------------------------------- writing


def _new_doc() -> ezdxf.document.Drawing:
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    doc.header["$INSUNITS"] = 4  # millimetres
    doc.header["$MEASUREMENT"] = 1  # metric
    return doc


def _ensure_layer(doc: ezdxf.document.Drawing, name: str) -> None:
    if name in doc.layers:
        return
    colour, desc = LAYERS.get(name, (7, ""))
    layer = doc.layers.add(name, color=colour)
    layer.description = desc
    if name in ("CENTROID", "PRECURSOR"):
        layer.dxf.linetype = "DASHED"
    if name == "CENTROID":
        layer.dxf.plot = 0  # reference only: not for plotting or cutting


def _add_segments(msp, segs: list[Segment], layer: str) -> None:
    for s in segs:
        if s.centre is None:
            msp.add_line(tuple(s.start), tuple(s.end), dxfattribs={"layer": layer})
            continue
        a0 = np.degrees(np.arctan2(s.start[1] - s.centre[1], s.start[0] - s.centre[0]))
        a1 = np.degrees(np.arctan2(s.end[1] - s.centre[1], s.end[0] - s.centre[0]))
        if not s.ccw:  # DXF arcs run counter-clockwise from start to end angle
            a0, a1 = a1, a0
        msp.add_arc(tuple(s.centre), s.radius, float(a0), float(a1), dxfattribs={"layer": layer})


def _add_lwpolyline(msp, points: np.ndarray, close: bool, layer: str) -> None:
    """An LWPOLYLINE of ``points`` (n, 2), in time linear in n: ezdxf's
    add_lwpolyline appends vertex by vertex, copying its array each time
    (quadratic: 40 s for the 90,000 vertices of one long outline)."""
    pl = msp.add_lwpolyline([], close=close, dxfattribs={"layer": layer})
    pts = np.asarray(points, dtype=float)
    # the vertex format is (x, y, start width, end width, bulge)
    pl.lwpoints.set(np.column_stack([pts[:, :2], np.zeros((len(pts), 3))]))


def write_dxf(
    drawing: Drawing,
    path: Path,
    layers: list[str] | None = None,
    lines_arcs: bool = False,
    tol: float = CHORD_TOL,
) -> Path:
    """Write the chosen layers (default: all) of ``drawing`` to ``path``.

    With ``lines_arcs`` only LINE and ARC entities are written: loops as chained
    segments, open paths as lines, and texts left out (they are neither).
    """
    doc = _new_doc()
    msp = doc.modelspace()
    want = (lambda _name: True) if layers is None else (lambda name: name in layers)
    for name, rings in drawing.loops.items():
        if not want(name):
            continue
        _ensure_layer(doc, name)
        for i, ring in enumerate(rings):
            if lines_arcs:
                _add_segments(msp, drawing.segments(name, i, tol), name)
            else:
                _add_lwpolyline(msp, ring, True, name)
    for name, paths in drawing.paths.items():
        if not want(name):
            continue
        _ensure_layer(doc, name)
        for p in paths:
            if lines_arcs:
                for a, b in zip(p[:-1], p[1:], strict=True):
                    msp.add_line(tuple(a), tuple(b), dxfattribs={"layer": name})
            else:
                _add_lwpolyline(msp, p, False, name)
    if not lines_arcs:
        for t in drawing.texts:
            if not want(t.layer):
                continue
            _ensure_layer(doc, t.layer)
            msp.add_text(
                t.text, height=t.height, dxfattribs={"layer": t.layer, "insert": t.insert}
            )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # rendered in memory and written all or nothing (ezdxf's saveas writes in place)
    stream = io.StringIO()
    doc.write(stream)
    atomic_write(path, stream.getvalue().encode(doc.output_encoding, errors="dxfreplace"),
                 "DXF file")
    return path
