"""Export of a caged framework (Sec. 2.5.2): the ellipsoid preset's 8 ribbons of
different shapes through one rigid joint O. Every file must cover every ribbon:
one united cut part with the joint, the thin layer likewise, a wedge for each
of the 16 bonded ends with that end's own incline and twist, and a placement
sheet with all 16 sites. Built once per module at 30 elements per ribbon."""

from __future__ import annotations

import dataclasses
import json

import ezdxf
import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Point, Polygon

from studio.export import DocumentError, ExportOptions, export_all
from studio.export.placement import Site, best_biaxial
from studio.export.report import arm_profile

N_RIBBONS = 8


def _ellipsoid(**changes):
    from studio.design.document import load_source

    doc = load_source("ellipsoid")
    return dataclasses.replace(doc, design=dataclasses.replace(doc.design, elements=30,
                                                               **changes))


@pytest.fixture(scope="module")
def design_doc():
    from studio.design.output import design_document

    return json.loads(json.dumps(design_document(_ellipsoid())))


@pytest.fixture(scope="module")
def solve_doc():
    """A solve document of the framework with width variables (a sandwich)."""
    from studio.assembly.report import solve_document
    from studio.assembly.simulate import simulate
    from studio.design.surfaces import resolve_surface

    doc = _ellipsoid(widths=((0.6, 0.8),) * N_RIBBONS)
    surface = resolve_surface(doc.design.surface)
    return json.loads(json.dumps(solve_document(doc, simulate(doc, surface=surface), surface)))


@pytest.fixture(scope="module")
def design_export(tmp_path_factory, design_doc):
    out = tmp_path_factory.mktemp("caged_design")
    return out, export_all(design_doc, out, ExportOptions(figure=False))


@pytest.fixture(scope="module")
def solve_export(tmp_path_factory, solve_doc):
    out = tmp_path_factory.mktemp("caged_solve")
    return out, export_all(solve_doc, out, ExportOptions())


def _loops(path, layer):
    doc = ezdxf.readfile(path)
    out = []
    for e in doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]'):
        out.append((np.array(list(e.get_points("xy"))), bool(e.closed)))
    return out


def _is_mark(p):
    return len(p) == 12 and np.allclose(np.ptp(p, axis=0), 6.0)


def _signed_area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _outer(path, layer):
    """The cut's one closed outer boundary (the only counter-clockwise contour
    that is not a registration mark) and the holes."""
    loops = [(p, closed) for p, closed in _loops(path, layer) if not _is_mark(p)]
    assert all(closed for _, closed in loops)
    outer = [p for p, _ in loops if _signed_area(p) > 0]
    holes = [p for p, _ in loops if _signed_area(p) < 0]
    assert len(outer) == 1, f"{len(outer)} outer boundaries on {layer}"
    return Polygon(outer[0]), holes


def _ribbon_polygon(rib, edges=("left", "right")):
    o = rib["precursor"]["outline"]
    left, right = (np.asarray(o[k])[:, -2:] for k in edges)
    return Polygon(np.vstack([left, right[::-1]])).buffer(0)


def _flat_points(rib):
    return np.asarray(rib["precursor"]["points"])[:, -2:]


def _joint(doc):
    (joint,) = doc["joints"]
    members = {m["ribbon"]: m["node"] for m in joint["members"]}
    assert sorted(members) == list(range(N_RIBBONS))
    return members


def test_thick_cut_is_one_part_enclosing_every_ribbon_and_the_joint(design_export,
                                                                    design_doc):
    out, summary = design_export
    cut, holes = _outer(out / "precursor_thick.dxf", "CUT_THICK")
    assert summary.data["precursor"]["parts"] == 1
    grown = cut.buffer(2e-3)  # the drawn polyline is within the 1 um chord tolerance
    for rib in design_doc["ribbons"]:
        pts = shapely.points(_flat_points(rib))
        assert np.all(shapely.covered_by(pts, grown)), f"ribbon {rib['index']} leaves the cut"
        assert _ribbon_polygon(rib).difference(grown).area < 1e-6
        # the ends are on the boundary, not inside material of a neighbour's
        for k in (0, -1):
            assert cut.exterior.distance(Point(_flat_points(rib)[k])) < 1e-2
    # every ribbon's joint node is O on the flat, and the region around it is
    # solid: the cut covers the hull of the arms within the joint radius
    members = _joint(design_doc)
    nodes = np.array([_flat_points(r)[members[r["index"]]] for r in design_doc["ribbons"]])
    assert np.ptp(nodes, axis=0).max() < 1e-9
    (rec,) = summary.data["precursor"]["joints"]
    assert rec["solid"] and rec["radius"] > 0
    disc = Point(nodes[0]).buffer(rec["radius"], quad_segs=64)
    hub = shapely.unary_union([_ribbon_polygon(r).intersection(disc)
                               for r in design_doc["ribbons"]]).convex_hull
    assert hub.difference(grown).area < 1e-6
    assert not [h for h in holes if Polygon(h).intersects(disc)]


def test_fused_neighbours_are_the_overlaps_outside_the_joint(design_export, design_doc):
    """A framework's flat neighbours may overlap beyond the joint (they tile
    the target, not the plane): the cut fuses them, and the export lists
    exactly the pairs an independent overlap of the document's outlines finds."""
    _, summary = design_export
    ribs = design_doc["ribbons"]
    (rec,) = summary.data["precursor"]["joints"]
    keep_out = Point(rec["centre"]).buffer(rec["radius"], quad_segs=64)
    expected = {}
    for i in range(len(ribs)):
        for j in range(i + 1, len(ribs)):
            x = _ribbon_polygon(ribs[i]).intersection(_ribbon_polygon(ribs[j]))
            area = x.difference(keep_out).area
            if area > 1e-3:
                expected[(i, j)] = area
    got = {tuple(f["ribbons"]): f["area"] for f in summary.data["precursor"]["fused"]}
    assert set(got) == set(expected)
    for pair, area in expected.items():
        assert got[pair] == pytest.approx(area, rel=1e-2)
        assert any(f"ribbons {pair[0]} and {pair[1]} overlap" in f for f in summary.flags)


def _two_straight_ribbons(angle, width, L=40.0):
    """Two straight ribbons through O at ``angle`` (rad) with a caged joint at
    their middle nodes (joint radius 0.05 L)."""
    import synthetic as sy

    c, s = np.cos(angle) * L / 2, np.sin(angle) * L / 2
    doc = sy.design_doc([sy.straight_ribbon(0, (-L / 2, 0.0), (L / 2, 0.0), width),
                         sy.straight_ribbon(1, (-c, -s), (c, s), width)])
    doc["strategy"] = {"name": "caged", "central_fraction": 0.05}
    doc["joints"] = [{"name": "O", "members": [{"ribbon": 0, "node": 20},
                                              {"ribbon": 1, "node": 20}]}]
    return doc


def test_fused_reach_and_area_of_two_strips_are_analytic(tmp_path):
    # strips of width w crossing at gamma overlap in a rhombus of area
    # w^2 / sin(gamma) whose far corners lie w / (2 sin(gamma / 2)) from O
    w, gamma = 3.0, np.radians(20.0)
    summary = export_all(_two_straight_ribbons(gamma, w), tmp_path / "a",
                         ExportOptions(figure=False))
    (f,) = summary.data["precursor"]["fused"]
    assert f["ribbons"] == [0, 1]
    assert f["reach"] == pytest.approx(w / (2 * np.sin(gamma / 2)), rel=1e-6)
    rhombus, disc = w * w / np.sin(gamma), np.pi * 2.0 ** 2
    assert rhombus - disc < f["area"] < rhombus
    assert summary.data["precursor"]["parts"] == 1
    # at 90 deg the 2 mm strips overlap in a square inside the 2 mm joint radius
    summary = export_all(_two_straight_ribbons(np.pi / 2, 2.0), tmp_path / "b",
                         ExportOptions(figure=False))
    assert summary.data["precursor"]["fused"] == []
    assert not any("overlap on the flat" in f for f in summary.flags)


def test_thin_layer_is_one_part_at_full_widths(solve_export, solve_doc):
    out, summary = solve_export
    assert summary.data["precursor"]["sandwich"] is True
    thin, _ = _outer(out / "precursor_thin.dxf", "CUT_THIN")
    thick, _ = _outer(out / "precursor_thick.dxf", "CUT_THICK")
    assert thin.area > thick.area
    assert thick.difference(thin.buffer(2e-3)).area < 1e-6
    for rib in solve_doc["ribbons"]:
        pts = np.asarray(rib["precursor"]["points"])[:, -2:]
        E2 = np.asarray(rib["precursor"]["E2"])[:, -2:]
        half = 0.5 * np.asarray(rib["width_full"])[:, None]
        edges = shapely.points(np.vstack([pts + 0.999 * half * E2, pts - 0.999 * half * E2]))
        assert np.all(shapely.covered_by(edges, thin.buffer(2e-3))), rib["index"]


def _stl(out, rec):
    return trimesh.load(out / rec["file"], file_type="stl")


def test_a_wedge_for_every_end_with_its_own_incline_and_twist(design_export, design_doc):
    out, summary = design_export
    recs = {(w["ribbon"], w["end"]): w for w in summary.data["wedges"]}
    ends = {(r["index"], e["name"]): (r, e) for r in design_doc["ribbons"] for e in r["ends"]}
    assert len(ends) == 2 * N_RIBBONS and set(recs) == set(ends)
    stls = sorted(p.name for p in (out / "wedges").glob("wedge_r*.stl"))
    assert len(stls) == 2 * N_RIBBONS
    twists = set()
    for key, (rib, end) in ends.items():
        rec = recs[key]
        m = _stl(out, rec)
        assert m.is_watertight and m.is_winding_consistent and m.volume > 0, rec["name"]
        e1 = np.asarray(rib["target"]["e1"])[end["node"]]
        e1 = e1 / np.linalg.norm(e1)
        # the bonding face looks along -e1 of this end (flat E1 = -X)
        k = int(np.argmax(m.face_normals @ -e1))
        assert m.face_normals[k] @ -e1 > np.cos(np.radians(0.1)), rec["name"]
        tilt = np.degrees(np.arccos(np.clip(m.face_normals[k][0], -1.0, 1.0)))
        assert tilt == pytest.approx(np.degrees(end["incline"]), abs=0.1)
        assert rec["incline_deg"] == pytest.approx(np.degrees(end["incline"]), abs=1e-9)
        assert rec["twist_deg"] == pytest.approx(np.degrees(end["twist"]), abs=1e-9)
        twists.add(round(rec["twist_deg"], 6))
    # the ribbons differ: their ends are not copies of ribbon 0's
    assert len(twists) > 2


def test_placement_sheet_lists_every_site_at_its_precursor_end(design_export, design_doc):
    out, summary = design_export
    ends = [(r["index"], e) for r in design_doc["ribbons"] for e in r["ends"]]
    points = {r["index"]: _flat_points(r) for r in design_doc["ribbons"]}
    want = {(i, e["name"]): points[i][e["node"]] for i, e in ends}
    sites = summary.data["prestrain"]["sites"]
    assert len(sites) == len(ends) == 2 * N_RIBBONS
    for s in sites:
        assert np.allclose(s["site"], want[(s["ribbon"], s["end"])], atol=1e-9)
    # the end markers: 1 mm diamonds (the wedge footprints are 4-gons too)
    diamonds = [p for p, _ in _loops(out / "placement.dxf", "SITES")
                if len(p) == 4 and np.allclose(np.ptp(p, axis=0), 1.0)]
    centres = np.array([p.mean(axis=0) for p in diamonds])
    assert len(centres) == 2 * N_RIBBONS
    for key, p in want.items():
        assert np.min(np.linalg.norm(centres - p, axis=1)) < 1e-6, key
    labels = {e.dxf.text.split()[0] for e in ezdxf.readfile(out / "placement.dxf")
              .modelspace().query('TEXT[layer=="SITES"]')}
    assert {f"{i}{n}" for i, n in want} <= labels
    # a framework's ends are not on rays at equal angles: no one uniform
    # prestrain, and the sheet says what an unequal biaxial one leaves
    assert summary.data["prestrain"]["uniform"] is False
    bi = summary.data["prestrain"]["biaxial"]
    assert bi is not None and bi["strains"][0] > bi["strains"][1] > 0


def test_best_biaxial_recovers_an_exact_unequal_stretch():
    rng = np.random.default_rng(3)
    O = np.array([1.0, -2.0])
    a = np.radians(30.0)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    U = R @ np.diag([1.3, 1.1]) @ R.T
    sites = []
    for k, t in enumerate(rng.uniform(-20, 20, size=(10, 2))):
        p = O + U @ t
        sites.append(Site(k, "L", "", p, O + t, 0.0, 0.0, np.empty((0, 2))))
    bi = best_biaxial(sites, O)
    assert bi.strains == pytest.approx((0.3, 0.1), abs=1e-12)
    assert np.degrees(bi.direction) == pytest.approx(30.0, abs=1e-9)
    assert bi.misfit < 1e-9
    # one site moved by 1 mm: the fit can no longer carry every site home
    moved = dataclasses.replace(sites[0], precursor_point=sites[0].precursor_point + [1.0, 0])
    assert best_biaxial([moved] + sites[1:], O).misfit > 0.1


def test_solve_export_draws_each_ribbon_profile(solve_export, solve_doc):
    out, summary = solve_export
    assert summary.data["solved"] is True
    assert (out / "report.png").stat().st_size > 10_000
    centre = np.asarray(solve_doc["center"], dtype=float)
    for rib in solve_doc["ribbons"]:
        tgt = np.asarray(rib["target"]["points"])
        r = arm_profile(tgt, centre)
        # each arm unfolds to its own rim distance, on its own side of O
        for k, sign in ((0, -1.0), (-1, 1.0)):
            assert r[k] == pytest.approx(sign * np.linalg.norm(tgt[k, 1:] - centre[1:]))
        assert np.all(np.diff(r) > 0)


def test_central_hemisphere_cut_has_no_hub_and_no_fused_flag(tmp_path):
    """The central strategy's arms tile the joint (eq. 8): its cut is the plain
    union of the ribbons, as before, and nothing is flagged as fused."""
    from studio.design.central import CentralDesign
    from studio.design.document import DesignDocument
    from studio.design.output import design_document

    doc = json.loads(json.dumps(design_document(DesignDocument(
        design=CentralDesign(surface="hemisphere", elements=30)))))
    summary = export_all(doc, tmp_path, ExportOptions(figure=False))
    pre = summary.data["precursor"]
    assert pre["hub_area"] == 0.0 and pre["fused"] == [] and pre["parts"] == 1
    plain = shapely.unary_union([_ribbon_polygon(r) for r in doc["ribbons"]])
    assert pre["thick_area"] == pytest.approx(plain.area, rel=1e-5)
    assert summary.data["prestrain"]["uniform"] is True


@pytest.mark.parametrize("value, expect", [
    ("x", "joints must be a list, got str"),
    ([5], "joints[0] must be an object with a members list"),
    ([{"members": [{"ribbon": 0, "node": "a"}]}],
     "joints[0] member ribbon and node must be integers"),
    ([{"members": [{"ribbon": 0, "node": 999}]}], "joints[0]: node 999 is not a node of ribbon 0"),
])
def test_malformed_joints_are_refused_in_one_line(tmp_path, design_doc, value, expect):
    doc = dict(design_doc, joints=value)
    with pytest.raises(DocumentError) as err:
        export_all(doc, tmp_path / "out", ExportOptions(figure=False))
    assert expect in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()
