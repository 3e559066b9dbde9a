"""Export of a width-profiled design (issue 12), read back with ezdxf: the cut
outline follows w(S) = max(w_eq8(S) w-bar(S), min_width), the sandwich's thin
layer is cut at eq. 8's full width on its own layer, and the report carries
the narrowest width, the largest strain and each bonded end against its wedge."""

from __future__ import annotations

import copy
import json

import ezdxf
import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from studio.export import ExportOptions, export_all
from studio.export.document import DocumentError

#: w-bar from the joint to the bonded end; the end narrows below min_width, so
#: the cut is clipped there and the end is too narrow for its wedge
PROFILE = (1.0, 0.7, 0.45, 0.05)
MIN_WIDTH = 0.5


@pytest.fixture(scope="module")
def profiled():
    """A real solve document (`studio solve --json`'s) of a profiled hemisphere."""
    from studio.assembly.report import solve_document
    from studio.assembly.simulate import simulate
    from studio.design.central import CentralDesign
    from studio.design.document import DesignDocument
    from studio.design.profile import manufacturing
    from studio.design.surfaces import resolve_surface

    doc = DesignDocument(design=CentralDesign(surface="hemisphere", elements=40,
                                              width_profile=PROFILE, min_width=MIN_WIDTH))
    surface = resolve_surface("hemisphere")
    sim = simulate(doc, surface=surface)
    out = solve_document(doc, sim, surface)
    out["manufacturing"] = manufacturing(sim.build, sim.max_strain)
    return json.loads(json.dumps(out))  # as the file holds it


@pytest.fixture(scope="module")
def exported(profiled, tmp_path_factory):
    out = tmp_path_factory.mktemp("profiled")
    return out, export_all(profiled, out, ExportOptions())


def rings(path, layer: str) -> list[np.ndarray]:
    doc = ezdxf.readfile(path)
    out = []
    for e in doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]'):
        p = np.array(list(e.get_points("xy")))
        if len(p) == 12 and np.allclose(np.ptp(p, axis=0), 6.0):
            continue  # a registration mark
        out.append(p)
    return out


def half_widths(ring: np.ndarray, centroid: np.ndarray, E2: np.ndarray) -> np.ndarray:
    """How far the cut reaches from each centroid point along +E2 and -E2 (mm):
    the piece of the line through it along E2 that lies in the cut (at an end
    node, the end cap itself)."""
    poly = Polygon(ring).buffer(1e-6)  # an end node lies on the cap itself
    out = []
    for c, e in zip(centroid, E2, strict=True):
        hit = LineString([c - 30.0 * e, c + 30.0 * e]).intersection(poly)
        piece = min(getattr(hit, "geoms", [hit]), key=lambda g: g.distance(Point(c)))
        assert piece.distance(Point(c)) < 1e-6, "the centroid point is not in the cut"
        t = [float(np.dot(np.asarray(q) - c, e)) for q in piece.coords]
        out.append([max(t), -min(t)])
    return np.array(out)


def expected_width(rib: dict) -> np.ndarray:
    """w(S) of the profile, from the document's own eq. 8 width and the PCHIP."""
    from studio.design.width import profile_width

    S = np.asarray(rib["S"])
    return np.maximum(np.asarray(rib["width_full"]) * profile_width(S, S[-1], PROFILE),
                      MIN_WIDTH)


def test_the_cut_follows_the_width_profile(profiled, exported):
    out, summary = exported
    (thick,) = rings(out / "precursor.dxf", "CUT_THICK")  # one part, no holes
    S = np.asarray(profiled["ribbons"][0]["S"])
    keep = np.abs(S - 0.5 * S[-1]) > 0.2 * S[-1]  # away from the joint, where arms unite
    checked = 0
    for rib in profiled["ribbons"]:
        centroid = np.asarray(rib["precursor"]["points"])[:, 1:][keep]
        E2 = np.asarray(rib["precursor"]["E2"])[:, 1:][keep]
        d = half_widths(thick, centroid, E2)
        w = expected_width(rib)[keep]
        # both edges at w/2: within the export's chord tolerance and the resampling
        np.testing.assert_allclose(d[:, 0], 0.5 * w, atol=2e-3)
        np.testing.assert_allclose(d[:, 1], 0.5 * w, atol=2e-3)
        checked += len(w)
    assert checked >= 8 * 20
    w = expected_width(profiled["ribbons"][0])
    assert w[0] == MIN_WIDTH and w[-1] == MIN_WIDTH  # the ends are clipped at min_width
    assert np.ptp(w[keep]) > 3.0  # mm: a real profile, not a uniform strip


def test_the_sandwich_layer_is_cut_at_the_full_width(profiled, exported):
    out, summary = exported
    (thin,) = rings(out / "precursor.dxf", "CUT_THIN")
    (thin_only,) = rings(out / "precursor_thin.dxf", "CUT_THIN")
    np.testing.assert_allclose(thin, thin_only)
    assert not rings(out / "precursor_thin.dxf", "CUT_THICK")
    S = np.asarray(profiled["ribbons"][0]["S"])
    keep = np.abs(S - 0.5 * S[-1]) > 0.2 * S[-1]
    for rib in profiled["ribbons"]:
        centroid = np.asarray(rib["precursor"]["points"])[:, 1:][keep]
        E2 = np.asarray(rib["precursor"]["E2"])[:, 1:][keep]
        d = half_widths(thin, centroid, E2)
        full = np.asarray(rib["width_full"])[keep]
        np.testing.assert_allclose(d, 0.5 * np.column_stack([full, full]), atol=2e-3)
    report = json.loads((out / "report.json").read_text())
    pre = report["precursor"]
    assert pre["sandwich"] is True
    assert pre["thin_area"] > pre["thick_area"] * 1.2
    assert summary.files["precursor_thin"].exists()


def test_the_report_gives_width_strain_and_the_wedge_ends(profiled, exported):
    out, summary = exported
    report = json.loads((out / "report.json").read_text())
    m = report["manufacturing"]
    widths = np.asarray(profiled["ribbons"][0]["width"])
    assert m["min_width"] == pytest.approx(float(widths.min()))
    assert m["min_width"] == pytest.approx(MIN_WIDTH)
    assert m["min_width_setting"] == MIN_WIDTH
    assert m["width_profile"] == pytest.approx(list(PROFILE))
    assert m["max_strain"] == pytest.approx(report["max_strain"])
    assert 0.0 < m["max_strain"] < 0.05
    assert {(e["ribbon"], e["name"]) for e in m["ends"]} == {(0, "L"), (0, "R")}
    assert all(not e["wide_enough"] and e["width"] == pytest.approx(MIN_WIDTH)
               for e in m["ends"])
    narrow = [f for f in summary.flags if f.startswith("bonded end 0")]
    assert len(narrow) == 2 and all("narrower than the 1 mm" in f for f in narrow)
    assert (out / "report.png").stat().st_size > 10_000


def test_a_malformed_manufacturing_block_is_refused_naming_its_field(profiled, tmp_path):
    bad = copy.deepcopy(profiled)
    bad["manufacturing"]["min_width"] = "narrow"
    with pytest.raises(DocumentError, match=r"manufacturing\.min_width"):
        export_all(bad, tmp_path, ExportOptions(figure=False))
    bad["manufacturing"] = {**profiled["manufacturing"], "ends": [{"ribbon": "0"}]}
    with pytest.raises(DocumentError, match=r"manufacturing\.ends\[0\]"):
        export_all(bad, tmp_path, ExportOptions(figure=False))
    assert not any(tmp_path.iterdir())  # refused before touching the disk


def test_a_design_document_without_the_block_reports_none(profiled, tmp_path):
    plain = {k: v for k, v in profiled.items() if k != "manufacturing"}
    summary = export_all(plain, tmp_path, ExportOptions(figure=False))
    assert summary.to_json()["manufacturing"] is None
    assert summary.to_json()["precursor"]["sandwich"] is True
