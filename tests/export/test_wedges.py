"""STL wedges read back with trimesh and checked against the synthetic caps'
analytic end normals."""

from __future__ import annotations

import numpy as np
import pytest
import synthetic as sy
import trimesh

from studio.export import load_design
from studio.export.wedges import WedgeOptions, build_wedges

XHAT = np.array([1.0, 0.0, 0.0])


def analytic_e1(k: int, n: int, alpha0: float, end: str) -> np.ndarray:
    """Inward sphere normal at an end of cap ribbon k (eq. 3)."""
    phi = k * np.pi / n
    u3 = np.array([0.0, np.cos(phi), np.sin(phi)])
    a = -alpha0 if end == "L" else alpha0
    return -(np.cos(a) * XHAT + np.sin(a) * u3)


def wedge_files(out):
    return sorted(p for p in (out / "wedges").glob("wedge_r*.stl"))


def bonding_facets(mesh: trimesh.Trimesh, normal: np.ndarray, tol_deg: float = 0.1):
    cosang = mesh.face_normals @ normal
    return np.flatnonzero(cosang > np.cos(np.radians(tol_deg)))


def on_triangles(p: np.ndarray, tris: np.ndarray, tol: float = 1e-5) -> bool:
    """Whether p lies on one of the triangles (k, 3, 3), within tol (float32 STL)."""
    for a, b, c in tris:
        n = np.cross(b - a, c - a)
        n = n / np.linalg.norm(n)
        if abs((p - a) @ n) > tol:
            continue
        # barycentric coordinates in the triangle's plane
        m = np.column_stack([b - a, c - a])
        uv, *_ = np.linalg.lstsq(m, p - a, rcond=None)
        if uv.min() >= -1e-6 and uv.sum() <= 1 + 1e-6:
            return True
    return False


@pytest.mark.parametrize("which", ["star_export", "hemisphere_export"])
def test_every_wedge_is_a_clean_solid(which, request):
    out, summary = request.getfixturevalue(which)
    files = wedge_files(out)
    assert len(files) == 16
    for f in files:
        m = trimesh.load(f, file_type="stl")
        assert m.is_watertight and m.is_winding_consistent, f.name
        assert m.volume > 0, f.name
        assert np.all(m.area_faces > 1e-8), f.name
    bed = trimesh.load(out / "wedges" / "wedges_bed.stl", file_type="stl")
    assert bed.is_watertight and bed.volume > 0
    assert bed.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    parts = bed.split(only_watertight=True)
    assert len(parts) == 16
    boxes = [p.bounds for p in parts]
    for i in range(16):
        for j in range(i + 1, 16):
            a, b = boxes[i], boxes[j]
            apart = np.any(a[1, :2] <= b[0, :2] + 1e-9) or np.any(b[1, :2] <= a[0, :2] + 1e-9)
            assert apart, "wedges overlap on the print bed"


@pytest.mark.parametrize("which, alpha0", [("star_export", np.pi / 3),
                                           ("hemisphere_export", np.pi / 2)])
def test_bonding_face_normal_is_target_e1(which, alpha0, request):
    out, summary = request.getfixturevalue(which)
    lift = summary.data["wedge_lift"]
    for rec in summary.data["wedges"]:
        k, end = rec["ribbon"], rec["end"]
        e1 = analytic_e1(k, 8, alpha0, end)
        # the flat E1 is -X: the face looks the other way from the underside, -e1
        m = trimesh.load(out / rec["file"], file_type="stl")
        faces = bonding_facets(m, -e1)
        assert faces.size >= 2, rec["name"]
        # the lifted target end lies on that face's plane, and the face carries
        # the bonding region (width x bonding length) with its margins
        phi = k * np.pi / 8
        u3 = np.array([0.0, np.cos(phi), np.sin(phi)])
        a = -alpha0 if end == "L" else alpha0
        p = 25.0 * np.sin(a) * u3 + lift * XHAT  # target end, lifted
        e3 = -np.sin(a) * XHAT + np.cos(a) * u3
        e2 = np.cross(e3, e1)
        inward = e3 if end == "L" else -e3
        half = 0.5 * np.pi * 25.0 * np.sin(alpha0) / 8 + 1.0  # end width / 2 + margin
        corners = np.array([p + s * inward + h * e2 for s in (-1.0, 3.0) for h in (-half, half)])
        tris = m.triangles[faces]
        for c in corners:
            assert on_triangles(c, tris), rec["name"]
        assert m.area_faces[faces].sum() >= 4.0 * 2 * half - 1e-4


def test_face_angle_flags(star_export, hemisphere_export):
    _, cap = star_export
    _, hemi = hemisphere_export
    for rec in cap.data["wedges"]:
        assert rec["face_angle_deg"] == pytest.approx(60.0, abs=1e-9)
        assert rec["flags"] == [] and "_STEEP" not in rec["file"]
    assert len(hemi.data["wedges"]) == 16
    for rec in hemi.data["wedges"]:
        assert rec["face_angle_deg"] == pytest.approx(90.0, abs=1e-9)
        assert "steep" in rec["flags"] and rec["file"].endswith("_STEEP.stl")
    assert sum("exceeds the 85.0 deg limit" in f for f in hemi.flags) == 16
    assert len(hemi.flagged_wedges) == 16


def test_min_thickness_under_lowest_face_point(hemisphere_doc):
    design = load_design(hemisphere_doc)
    for t in (5.0, 3.0):
        ws = build_wedges(design, WedgeOptions(min_thickness=t))
        lows = [float(np.min(w.face[:, 0])) for w in ws.wedges]
        assert min(lows) == pytest.approx(t, abs=1e-12)
        for w in ws.wedges:
            # the substrate side is the plane X = 0 and nothing is below it
            assert w.mesh.bounds[0, 0] == pytest.approx(0.0, abs=1e-12)


def test_overhanging_face_is_flagged_and_still_solid():
    design = load_design(sy.star_design(n=4, alpha0=np.radians(100.0)))
    ws = build_wedges(design)
    for w in ws.wedges:
        assert w.face_angle == pytest.approx(np.radians(100.0))
        assert {"steep", "overhang"} <= set(w.flags)
        assert w.mesh.is_watertight and w.mesh.volume > 0
        faces = bonding_facets(w.mesh, w.normal)
        assert faces.size >= 2


def test_flat_end_gives_a_box_with_level_face():
    design = load_design(sy.design_doc([sy.arc_ribbon(width=3.0)]))
    ws = build_wedges(design, WedgeOptions(min_thickness=5.0, margin=1.0, bonding_length=2.0))
    for w in ws.wedges:
        assert w.face_angle == pytest.approx(0.0, abs=1e-12)
        assert w.mesh.volume == pytest.approx(5.0 * (3.0 + 2) * (2.0 + 2), rel=1e-9)


def test_twist_the_wedge_cannot_build_is_flagged():
    doc = sy.star_design(n=2)
    doc["ribbons"][1]["ends"][0]["twist"] = float(np.radians(3.0))
    ws = build_wedges(load_design(doc))
    flagged = {(w.ribbon, w.end) for w in ws.wedges if "twist" in w.flags}
    assert flagged == {(1, "L")}
    assert all("_STEEP" not in w.name for w in ws.wedges)
