"""platform.stl read back with trimesh: one closed body that carries every
bonding face at its end's incline (the synthetic caps' analytic e1), at its
site, with its bonded region clear, and three raised registration marks."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import synthetic as sy
import trimesh
from test_wedges import analytic_e1, on_triangles

from studio.export import ExportOptions, export_all, load_design
from studio.export.bundle import OptionError
from studio.export.platform import PlatformOptions
from studio.export.wedges import TO_PRINTER, XHAT

PLUS_AREA = 2 * 6.0 * 0.8 - 0.8 * 0.8  # mm^2, the top of one 6 mm / 0.8 mm plus


def _body(path) -> trimesh.Trimesh:
    m = trimesh.load(path, file_type="stl")
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume > 0
    assert np.all(m.area_faces > 1e-10)
    assert len(m.split(only_watertight=False)) == 1, "the platform is not one body"
    return m


def _facets_along(mesh, n_studio, tol_deg=0.1):
    n = TO_PRINTER @ n_studio
    return mesh.triangles[mesh.face_normals @ n > np.cos(np.radians(tol_deg))]


def _check_faces(mesh, doc, summary, normal_of):
    """Every end's bonded region (bonding_length along the ribbon, its width
    across) lies on platform facets facing ``normal_of(ribbon, end)``, lifted
    by wedge_lift above the target end."""
    design = load_design(doc)
    lift = summary.data["wedge_lift"]
    bl = summary.data["precursor"]["bonding_length"]
    for rib in design.ribbons:
        width = np.maximum(rib.width, rib.width_full)
        for end in rib.ends:
            n = normal_of(rib.index, end)
            tris = _facets_along(mesh, n)
            assert len(tris), f"no facet faces along {rib.index}{end.name}'s normal"
            p = end.target_point + lift * XHAT
            inward, step = (end.e3, 1.0) if end.name == "L" else (-end.e3, -1.0)
            for a, side in [(0.01, 0.0), (0.99, 1), (0.99, -1), (0.01, 1), (0.5, -1)]:
                # the ribbon's own width there (the central strategy's narrows inwards)
                half = 0.49 * np.interp(end.S + step * a * bl, rib.S, width)
                q = p + a * bl * inward + side * half * end.e2
                assert on_triangles(TO_PRINTER @ q, tris, tol=2e-5), (rib.index, end.name, a, side)


@pytest.mark.parametrize("which, alpha0", [("star_export", np.pi / 3),
                                           ("hemisphere_export", np.pi / 2)])
def test_cap_platform_is_one_body_with_every_face_at_its_incline(which, alpha0, request):
    out, summary = request.getfixturevalue(which)
    mesh = _body(out / "platform.stl")
    doc = sy.star_design(n=8, alpha0=alpha0)
    # the face's outward normal is -e1, e1 the sphere's analytic inward normal
    _check_faces(mesh, doc, summary, lambda k, end: -analytic_e1(k, 8, alpha0, end.name))
    rec = summary.data["platform"]
    assert rec["shape"] == "ring" and rec["problems"] == []
    assert rec["triangles"] == len(mesh.faces)
    assert rec["volume"] == pytest.approx(mesh.volume, rel=1e-5)
    for f in rec["faces"]:
        assert f["angle_deg"] == pytest.approx(np.degrees(alpha0), abs=1e-6)
        assert f["error_deg"] == 0.0 and f["clear"] == 1.0
    # the platform stands on the substrate (z = X = 0) and keeps the wedges'
    # separate files beside it by default
    assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-6)
    assert summary.files["platform"] == out / "platform.stl"
    assert (out / "wedges" / "wedges_bed.stl").exists()
    steep = [f for f in summary.flags if f.startswith("platform: ") and "kept at" in f]
    if alpha0 > np.radians(85.0):
        assert steep == ["platform: 16 wedge faces steeper than 85.0 deg kept at the design's "
                         "angle (up to 90.0 deg; to 90 deg an upright wall prints without "
                         "supports, beyond it overhangs); --platform-faces capped turns them to "
                         "85.0 deg, "
                         "5.0 deg off their incline"]
    else:
        assert steep == []


def test_registration_marks_stand_on_the_ring(hemisphere_export):
    out, summary = hemisphere_export
    mesh = trimesh.load(out / "platform.stl", file_type="stl")
    opt = PlatformOptions()
    top = opt.thickness + opt.mark_height
    up = (mesh.face_normals[:, 2] > 1 - 1e-9) & (np.abs(mesh.triangles_center[:, 2] - top) < 1e-5)
    assert mesh.area_faces[up].sum() == pytest.approx(3 * PLUS_AREA, rel=1e-4)
    marks = np.array(summary.data["platform"]["marks"])
    assert marks.shape == (3, 2)
    centres = mesh.triangles_center[up][:, :2]
    for c in marks:
        near = np.linalg.norm(centres - c, axis=1) < 0.5 * np.hypot(6.0, 6.0)
        assert mesh.area_faces[up][near].sum() == pytest.approx(PLUS_AREA, rel=1e-4)
    # no turn about the platform's centre maps the three marks onto themselves
    sides = sorted(np.linalg.norm(marks[i] - marks[j]) for i, j in [(0, 1), (1, 2), (0, 2)])
    assert sides[1] - sides[0] > 1.0 or sides[2] - sides[1] > 1.0
    # and they are clear of every wedge's footprint
    from shapely.geometry import Point, Polygon

    for site in summary.data["prestrain"]["sites"]:
        foot = Polygon(np.array(site["outline"]) - np.array(site["site"]) + np.array(
            site["target"]))
        assert all(foot.distance(Point(c)) > 3.0 for c in marks)


def test_capped_faces_report_what_the_cap_costs(tmp_path, hemisphere_doc):
    summary = export_all(hemisphere_doc, tmp_path / "cap",
                         ExportOptions(figure=False, platform="single",
                                       platform_faces="capped"))
    mesh = _body(tmp_path / "cap" / "platform.stl")
    rec = summary.data["platform"]
    assert rec["faces_choice"] == "capped"
    for f in rec["faces"]:
        assert f["angle_deg"] == pytest.approx(85.0, abs=1e-9)
        assert f["error_deg"] == pytest.approx(5.0, abs=1e-9)
        n = np.array(f["normal"])
        assert np.degrees(np.arccos(n @ XHAT)) == pytest.approx(85.0, abs=1e-9)
        assert len(_facets_along(mesh, n))
    assert sum("capped at 85.0 deg, 5.0 deg off" in f for f in summary.flags) == 16
    # single: no separate wedges
    assert not (tmp_path / "cap" / "wedges").exists()
    assert all(w["file"] is None for w in summary.data["wedges"])


def _two_straight_ribbons(angle, width, L=80.0):
    c, s = np.cos(angle) * L / 2, np.sin(angle) * L / 2
    doc = sy.design_doc([sy.straight_ribbon(0, (-L / 2, 0.0), (L / 2, 0.0), width),
                         sy.straight_ribbon(1, (-c, -s), (c, s), width)])
    doc["strategy"] = {"name": "caged", "central_fraction": 0.05}
    doc["joints"] = [{"name": "O", "members": [{"ribbon": 0, "node": 20},
                                              {"ribbon": 1, "node": 20}]}]
    return doc


def test_wedges_that_do_not_overlap_still_make_one_platform(tmp_path):
    doc = _two_straight_ribbons(np.pi / 2, 3.0)
    summary = export_all(doc, tmp_path / "x", ExportOptions(figure=False, platform="single"))
    assert summary.data["wedge_overlaps"] == []
    mesh = _body(tmp_path / "x" / "platform.stl")
    # level faces (incline 0): the outward normal is +X
    _check_faces(mesh, doc, summary, lambda k, end: XHAT)
    assert summary.data["platform"]["shape"] == "ring"
    # four wedges and a ring: more than the wedges alone, less than the full hull
    wedge_volume = sum(w["volume"] for w in summary.data["wedges"])
    assert mesh.volume > wedge_volume


def test_one_ribbon_gets_a_plate(tmp_path):
    doc = sy.design_doc([sy.straight_ribbon(0, (-30.0, 0.0), (30.0, 0.0), 3.0)])
    summary = export_all(doc, tmp_path / "p", ExportOptions(figure=False, platform="single"))
    _body(tmp_path / "p" / "platform.stl")
    assert summary.data["platform"]["shape"] == "plate"


@pytest.fixture(scope="module")
def ellipsoid_doc():
    from studio.design.document import load_source
    from studio.design.output import design_document

    src = load_source("ellipsoid")
    src = dataclasses.replace(src, design=dataclasses.replace(src.design, elements=30))
    return json.loads(json.dumps(design_document(src)))


def test_caged_ellipsoid_platform(tmp_path, ellipsoid_doc):
    summary = export_all(ellipsoid_doc, tmp_path / "e",
                         ExportOptions(figure=False, platform="single"))
    mesh = _body(tmp_path / "e" / "platform.stl")
    normals = {(w["ribbon"], w["end"]): np.array(w["face_normal"]) for w in summary.data["wedges"]}
    _check_faces(mesh, ellipsoid_doc, summary, lambda k, end: normals[(k, end.name)])
    rec = summary.data["platform"]
    assert len(rec["faces"]) == 16 and rec["problems"] == []
    for f, w in zip(rec["faces"], summary.data["wedges"], strict=True):
        assert f["angle_deg"] == pytest.approx(w["incline_deg"], abs=1e-6)


def test_cli_writes_the_platform(tmp_path, capsys, star_doc):
    from studio.cli import main

    src = tmp_path / "d.json"
    src.write_text(json.dumps(star_doc))
    out = tmp_path / "o"
    assert main(["export", str(src), "--out", str(out), "--platform", "single",
                 "--no-figure"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["files"]["platform"] == "platform.stl"
    _body(out / "platform.stl")
    assert not (out / "wedges").exists()
    assert main(["export", str(src), "--out", str(tmp_path / "w"), "--platform", "wedges",
                 "--no-figure"]) == 0
    capsys.readouterr()
    assert not (tmp_path / "w" / "platform.stl").exists()
    assert (tmp_path / "w" / "wedges" / "wedges_bed.stl").exists()
    with pytest.raises(SystemExit) as exc:
        main(["export", str(src), "--out", str(out), "--platform", "one"])
    assert exc.value.code == 2
    assert "--platform" in capsys.readouterr().err


def test_bad_platform_options_are_refused():
    with pytest.raises(OptionError) as exc:
        ExportOptions(platform="one")
    assert exc.value.field == "platform"
    with pytest.raises(OptionError) as exc:
        ExportOptions(platform_faces="tilted")
    assert exc.value.field == "platform_faces"


@pytest.mark.parametrize("n", [2, 3, 4])
def test_few_ribbon_hemispheres_without_geometry_warnings(n, tmp_path):
    import warnings

    doc = sy.star_design(n=n, alpha0=np.pi / 2, name="hemisphere")
    with warnings.catch_warnings():
        # n = 4 once left zigzags in the Voronoi cells that GEOS's buffer warned on
        warnings.simplefilter("error", RuntimeWarning)
        summary = export_all(doc, tmp_path / "h", ExportOptions(figure=False, platform="single"))
    mesh = _body(tmp_path / "h" / "platform.stl")
    _check_faces(mesh, doc, summary, lambda k, end: -analytic_e1(k, n, np.pi / 2, end.name))
    assert summary.data["platform"]["problems"] == []
