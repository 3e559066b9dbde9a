"""The precursor DXF read back with ezdxf and checked against the synthetic
designs' closed-form geometry."""

from __future__ import annotations

import itertools

import ezdxf
import numpy as np
import pytest
import synthetic as sy
from scipy.integrate import quad
from shapely.geometry import LinearRing, Polygon

from studio.export import ExportOptions, export_all, load_design
from studio.export.dxf import lines_and_arcs
from studio.export.precursor import build_precursor, write_precursor

FAST = ExportOptions(figure=False)


def signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def is_mark(ring: np.ndarray) -> bool:
    """A registration mark: a 12-vertex plus sign of 6 mm."""
    span = ring.max(0) - ring.min(0)
    return len(ring) == 12 and np.allclose(span, 6.0)


def loops(path, layer: str) -> list[np.ndarray]:
    doc = ezdxf.readfile(path)
    out = []
    for e in doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]'):
        assert e.closed, f"open polyline on {layer}"
        out.append(np.array(list(e.get_points("xy"))))
    return out


def cut_area(path, layer="CUT_THICK") -> float:
    """Area enclosed by the cut: counter-clockwise outlines minus clockwise holes."""
    return sum(signed_area(r) for r in loops(path, layer) if not is_mark(r))


def export_one(doc, tmp_path, **kw):
    summary = export_all(doc, tmp_path, ExportOptions(figure=False, **kw))
    return summary


def test_file_reads_back_clean_in_mm(star_export):
    out, summary = star_export
    for name in ("precursor.dxf", "precursor_thick.dxf", "placement.dxf"):
        doc = ezdxf.readfile(out / name)
        assert not doc.audit().has_errors
        assert doc.header["$INSUNITS"] == 4
        assert doc.header["$MEASUREMENT"] == 1
    assert "precursor_thin" not in summary.files  # fixed width: no sandwich layer


def test_every_contour_closed_and_simple(star_export):
    out, _ = star_export
    for layer in ("CUT_THICK", "BONDING", "ENGRAVE"):
        rings = loops(out / "precursor.dxf", layer)
        assert rings, layer
        for r in rings:
            assert LinearRing(r).is_simple, f"self-intersecting contour on {layer}"
    # what each layer holds: one united outline and three marks, two end
    # patches per ribbon, the scale bar, one centroid line per ribbon
    cut = loops(out / "precursor.dxf", "CUT_THICK")
    assert sum(is_mark(r) for r in cut) == 3 and len(cut) == 4
    assert len(loops(out / "precursor.dxf", "BONDING")) == 16
    assert len(loops(out / "precursor.dxf", "ENGRAVE")) == 1
    doc = ezdxf.readfile(out / "precursor.dxf")
    assert len(doc.modelspace().query('LWPOLYLINE[layer=="CENTROID"]')) == 8
    assert "CUT_THIN" not in doc.layers
    # every end patch lies inside the cut outline
    (outline,) = [Polygon(r) for r in cut if not is_mark(r)]
    for r in loops(out / "precursor.dxf", "BONDING"):
        assert outline.buffer(1e-6).contains(Polygon(r))


def test_single_ribbon_area_is_integral_of_width(tmp_path):
    alpha0 = np.pi / 3
    doc = sy.design_doc([sy.cap_ribbon(0, 8, alpha0=alpha0)])
    export_one(doc, tmp_path)
    expected = sy.cap_area(25.0, alpha0, 8, 0.05)
    assert cut_area(tmp_path / "precursor.dxf") == pytest.approx(expected, rel=1e-6)


def test_curved_ribbon_area_length_and_chord_error(tmp_path):
    rho, w, sweep = 15.0, 3.0, np.radians(200.0)
    doc = sy.design_doc([sy.arc_ribbon(rho=rho, width=w, sweep=sweep)])
    export_one(doc, tmp_path)
    Ls = rho * sweep
    assert cut_area(tmp_path / "precursor.dxf") == pytest.approx(w * Ls, rel=1e-6)
    # every vertex and every segment midpoint of the edges lies within 1 um of
    # the analytic edge circles (the end caps are radial segments)
    (ring,) = loops(tmp_path / "precursor.dxf", "CUT_THICK")[:1]
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        ra, rb = np.linalg.norm(a), np.linalg.norm(b)
        if abs(ra - rb) > 1e-6:
            continue  # an end cap
        rm = np.linalg.norm(0.5 * (a + b))
        edge = rho + w / 2 if ra > rho else rho - w / 2
        assert abs(ra - edge) < 1e-3 and abs(rm - edge) < 1e-3
    doc_dxf = ezdxf.readfile(tmp_path / "precursor.dxf")
    (c,) = doc_dxf.modelspace().query('LWPOLYLINE[layer=="CENTROID"]')
    pts = np.array(list(c.get_points("xy")))
    assert np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)) == pytest.approx(Ls, rel=1e-6)


def test_star_lengths_match_Ls(star_export, star_doc):
    out, _ = star_export
    doc = ezdxf.readfile(out / "precursor.dxf")
    lines = doc.modelspace().query('LWPOLYLINE[layer=="CENTROID"]')
    assert len(lines) == 8
    Ls = star_doc["ribbons"][0]["length"]
    for c in lines:
        pts = np.array(list(c.get_points("xy")))
        assert np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)) == pytest.approx(Ls, rel=1e-6)


def test_cross_union_area_is_analytic(tmp_path):
    L, w = 40.0, 3.0
    doc = sy.design_doc([
        sy.straight_ribbon(0, (-L / 2, 0.0), (L / 2, 0.0), w),
        sy.straight_ribbon(1, (0.0, -L / 2), (0.0, L / 2), w),
    ])
    export_one(doc, tmp_path)
    assert cut_area(tmp_path / "precursor.dxf") == pytest.approx(2 * L * w - w * w, rel=1e-9)


def test_star_area_is_single_areas_minus_overlaps(star_export, star_doc):
    """Union by inclusion-exclusion over the input outlines' intersections,
    against the cut the DXF holds."""
    out, _ = star_export
    polys = []
    for r in star_doc["ribbons"]:
        left = np.asarray(r["precursor"]["outline"]["left"])[:, -2:]
        right = np.asarray(r["precursor"]["outline"]["right"])[:, -2:]
        polys.append(Polygon(np.vstack([left, right[::-1]])))
    single = sy.cap_area(25.0, np.pi / 3, 8, 0.05)
    overlap = 0.0  # sum of single areas minus the union, by inclusion-exclusion
    for k in range(2, len(polys) + 1):
        for combo in itertools.combinations(polys, k):
            inter = combo[0]
            for p in combo[1:]:
                inter = inter.intersection(p)
                if inter.is_empty:
                    break
            overlap += (-1) ** k * inter.area
    expected = 8 * single - overlap
    assert cut_area(out / "precursor.dxf") == pytest.approx(expected, rel=2e-6)


def test_sandwich_layers(sandwich_export):
    out, summary = sandwich_export
    assert {"precursor", "precursor_thick", "precursor_thin"} <= set(summary.files)
    thin = ezdxf.readfile(out / "precursor_thin.dxf")
    thick = ezdxf.readfile(out / "precursor_thick.dxf")
    assert "CUT_THICK" not in thin.layers and "CUT_THIN" in thin.layers
    assert "CUT_THIN" not in thick.layers and "BONDING" in thick.layers
    # the thin layer (full widths) covers more than the thick one (w w-bar < w)
    assert cut_area(out / "precursor_thin.dxf", "CUT_THIN") > cut_area(out / "precursor_thick.dxf")


def test_sandwich_single_ribbon_areas(tmp_path):
    alpha0 = np.pi / 3
    doc = sy.design_doc([sy.cap_ribbon(0, 8, alpha0=alpha0, sandwich=True)], sandwich=True)
    export_one(doc, tmp_path)
    full = sy.cap_area(25.0, alpha0, 8, 0.05)
    assert cut_area(tmp_path / "precursor_thin.dxf", "CUT_THIN") == pytest.approx(full, rel=1e-6)
    S = np.linspace(0.0, 2 * 25.0 * alpha0, 400001)
    w = sy.cap_width(S / 25.0 - alpha0, 25.0, alpha0, 8, 0.05) * sy.wbar(S, S[-1])
    reduced = float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(S)))
    assert cut_area(tmp_path / "precursor_thick.dxf") == pytest.approx(reduced, rel=1e-6)


def test_registration_marks_align_thin_and_thick(sandwich_export):
    out, _ = sandwich_export
    thick = [r for r in loops(out / "precursor_thick.dxf", "CUT_THICK") if is_mark(r)]
    thin = [r for r in loops(out / "precursor_thin.dxf", "CUT_THIN") if is_mark(r)]
    assert len(thick) == len(thin) == 3
    for a, b in zip(thick, thin, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    cut = np.vstack([r for r in loops(out / "precursor_thin.dxf", "CUT_THIN") if not is_mark(r)])
    lo, hi = cut.min(0), cut.max(0)
    for m in thick:
        c = m.mean(0)
        assert np.any(c < lo) or np.any(c > hi)


def test_bonding_patches_are_end_regions(tmp_path):
    rho, w = 15.0, 3.0
    doc = sy.design_doc([sy.arc_ribbon(rho=rho, width=w)])
    export_one(doc, tmp_path, bonding_length=2.5)
    patches = loops(tmp_path / "precursor.dxf", "BONDING")
    assert len(patches) == 2
    for p in patches:
        # an annular sector of the ribbon, 2.5 mm along the centroid
        assert abs(signed_area(p)) == pytest.approx(w * 2.5, rel=1e-4)


def test_engrave_holds_labels_scale_bar_and_name(star_export):
    out, _ = star_export
    doc = ezdxf.readfile(out / "precursor.dxf")
    texts = {t.dxf.text for t in doc.modelspace().query('TEXT[layer=="ENGRAVE"]')}
    assert {"0L", "0R", "7L", "7R", "10 mm", "cap"} <= texts
    bars = [r for r in loops(out / "precursor.dxf", "ENGRAVE") if len(r) == 4]
    assert any(np.isclose(np.ptp(r[:, 0]), 10.0) for r in bars)


def test_kerf_offsets_outline_by_half(tmp_path):
    L, w, k = 30.0, 2.0, 0.2
    doc = sy.design_doc([sy.straight_ribbon(0, (-L / 2, 0.0), (L / 2, 0.0), w)])
    export_one(doc, tmp_path, kerf=k)
    assert cut_area(tmp_path / "precursor.dxf") == pytest.approx((L + k) * (w + k), rel=1e-9)


def test_union_holes_are_separate_contours(tmp_path):
    doc = sy.holes_design()
    export_one(doc, tmp_path)
    rings = [r for r in loops(tmp_path / "precursor.dxf", "CUT_THICK") if not is_mark(r)]
    outer = [r for r in rings if signed_area(r) > 0]
    holes = [r for r in rings if signed_area(r) < 0]
    assert len(outer) == 1 and len(holes) == 1
    # straight strip |z| < 1 (60 x 2) and annulus 14 < r < 16 over 240 deg cross
    # twice in the same curved quadrilateral
    cross, _ = quad(lambda z: np.sqrt(16.0**2 - z**2) - np.sqrt(14.0**2 - z**2), -1.0, 1.0,
                    epsabs=1e-12)
    expected = 60.0 * 2.0 + 2.0 * 15.0 * np.radians(240.0) - 2 * cross
    assert cut_area(tmp_path / "precursor.dxf") == pytest.approx(expected, rel=1e-6)


def _chain_area(doc, layer: str) -> tuple[float, int]:
    """Chain LINE/ARC entities into loops, check each closes, return the enclosed
    area (arcs flattened finely) and the number of loops."""
    segs = []
    for e in doc.modelspace().query(f'*[layer=="{layer}"]'):
        t = e.dxftype()
        assert t in ("LINE", "ARC"), t
        if t == "LINE":
            segs.append(np.array([[e.dxf.start.x, e.dxf.start.y], [e.dxf.end.x, e.dxf.end.y]]))
        else:
            c, r = np.array([e.dxf.center.x, e.dxf.center.y]), e.dxf.radius
            a0, a1 = np.radians(e.dxf.start_angle), np.radians(e.dxf.end_angle)
            if a1 < a0:
                a1 += 2 * np.pi
            a = np.linspace(a0, a1, 2000)
            segs.append(c + r * np.column_stack([np.cos(a), np.sin(a)]))
    unused = list(range(len(segs)))
    total, n_loops = 0.0, 0
    while unused:
        cur = segs[unused.pop(0)]
        pts = [cur]
        end = cur[-1]
        start = cur[0]
        while np.linalg.norm(end - start) > 1e-6:
            for j in unused:
                s = segs[j]
                if np.linalg.norm(s[0] - end) < 1e-6:
                    pts.append(s)
                    end = s[-1]
                elif np.linalg.norm(s[-1] - end) < 1e-6:
                    pts.append(s[::-1])
                    end = s[0]
                else:
                    continue
                unused.remove(j)
                break
            else:
                raise AssertionError("a LINE/ARC loop does not close")
        ring = np.vstack(pts)
        if not is_mark(np.unique(ring.round(9), axis=0)) or len(pts) != 12:
            total += signed_area(ring)
        n_loops += 1
    return total, n_loops


def test_lines_arcs_mode_writes_closed_loops(tmp_path):
    rho, w, sweep = 15.0, 3.0, np.radians(200.0)
    doc = sy.design_doc([sy.arc_ribbon(rho=rho, width=w, sweep=sweep)])
    design = load_design(doc)
    pre = build_precursor(design)
    write_precursor(pre, tmp_path, lines_arcs=True)
    dxf = ezdxf.readfile(tmp_path / "precursor.dxf")
    assert not dxf.audit().has_errors
    kinds = {e.dxftype() for e in dxf.modelspace()}
    assert kinds <= {"LINE", "ARC"} and "ARC" in kinds
    area, n = _chain_area(dxf, "CUT_THICK")
    assert n == 1 + 3  # the ribbon and three marks
    # arcs are fitted to the vertices within tol / 4: the area may move by at
    # most that times the perimeter (about 1.7e-4 of it here)
    assert area == pytest.approx(w * rho * sweep, rel=1.7e-4)


def test_lines_and_arcs_reproduce_a_circle():
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = 10.0 * np.column_stack([np.cos(a), np.sin(a)])
    segs = lines_and_arcs(ring, 1e-3)
    assert all(s.centre is not None for s in segs) and len(segs) <= 4
    for s, t in zip(segs, segs[1:] + segs[:1], strict=True):
        np.testing.assert_allclose(s.end, t.start)
        assert s.radius == pytest.approx(10.0, rel=1e-9)
