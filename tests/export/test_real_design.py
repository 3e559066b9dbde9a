"""Export of real design documents made by studio.design (the hemisphere and
drum presets of the paper), checked against eq. 8 and the document's own ends."""

from __future__ import annotations

import ezdxf
import numpy as np
import pytest
import synthetic as sy
import trimesh

from studio.export import ExportOptions, export_all

design_api = pytest.importorskip("studio.design.output")


def make(surface: str, **kw) -> dict:
    from studio.design.central import CentralDesign
    from studio.design.document import DesignDocument

    return design_api.design_document(DesignDocument(design=CentralDesign(surface=surface, **kw)))


@pytest.fixture(scope="module")
def hemisphere():
    return make("hemisphere")


def cut_area(path, layer):
    doc = ezdxf.readfile(path)
    total = 0.0
    for e in doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]'):
        p = np.array(list(e.get_points("xy")))
        if len(p) == 12 and np.allclose(np.ptp(p, axis=0), 6.0):
            continue  # a registration mark
        x, y = p[:, 0], p[:, 1]
        total += 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return total


def test_hemisphere_ribbon_area_is_eq8(tmp_path, hemisphere):
    one = dict(hemisphere, ribbons=hemisphere["ribbons"][:1])
    export_all(one, tmp_path, ExportOptions(figure=False))
    # the hemisphere's meridian ribbon: w = pi rho / n, rho = 25 sin, uniform at the centre
    expected = sy.cap_area(25.0, np.pi / 2, 8, 0.05)
    assert cut_area(tmp_path / "precursor.dxf", "CUT_THICK") == pytest.approx(expected, rel=1e-6)


def test_hemisphere_rim_wedges_are_flagged_and_face_e1(tmp_path, hemisphere):
    summary = export_all(hemisphere, tmp_path, ExportOptions(figure=False))
    recs = summary.data["wedges"]
    assert len(recs) == 16
    ends = {(r["index"], e["name"]): e for r in hemisphere["ribbons"] for e in r["ends"]}
    e1_end = {}
    for r in hemisphere["ribbons"]:
        e1 = np.asarray(r["target"]["e1"])
        for e in r["ends"]:
            e1_end[(r["index"], e["name"])] = e1[e["node"]]
    for rec in recs:
        key = (rec["ribbon"], rec["end"])
        assert "steep" in rec["flags"]  # the rim needs about 90 deg
        assert rec["face_angle_deg"] == pytest.approx(np.degrees(ends[key]["incline"]), abs=1e-6)
        m = trimesh.load(tmp_path / rec["file"], file_type="stl")
        assert m.is_watertight and m.is_winding_consistent and m.volume > 0
        # the flat E1 is -X: the face looks along -e1, within 0.1 deg
        cos = m.face_normals @ -e1_end[key] / np.linalg.norm(e1_end[key])
        assert cos.max() > np.cos(np.radians(0.1))
    assert summary.data["prestrain"]["uniform"] is True


def test_drum_with_widths_cuts_both_layers(tmp_path):
    doc = make("drum", widths=(0.5, 0.8), n_ribbons=4)
    summary = export_all(doc, tmp_path, ExportOptions(figure=False))
    assert summary.data["precursor"]["sandwich"] is True
    assert {"precursor_thin", "precursor_thick"} <= set(summary.files)
    thin = cut_area(tmp_path / "precursor_thin.dxf", "CUT_THIN")
    thick = cut_area(tmp_path / "precursor_thick.dxf", "CUT_THICK")
    assert thin > thick > 0
