"""Bonding sites and the substrate prestrain, against the caps' closed forms."""

from __future__ import annotations

import copy

import ezdxf
import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from studio.export import load_design
from studio.export.placement import placement
from studio.export.wedges import build_wedges


def test_cap_prestrain_is_uniform_and_analytic(star_export):
    _, summary = star_export
    pre = summary.data["prestrain"]
    alpha0, R = np.pi / 3, 25.0
    expected = (R * alpha0) / (R * np.sin(alpha0)) - 1.0  # half length / rim radius - 1
    assert pre["uniform"] is True
    assert pre["value"] == pytest.approx(expected, rel=1e-9)
    assert len(pre["sites"]) == 16
    for s in pre["sites"]:
        assert s["prestrain"] == pytest.approx(expected, rel=1e-9)
        assert s["off_radial_deg"] == pytest.approx(0.0, abs=1e-6)


def _stretch_end(doc, ribbon: int, factor: float, turn: float = 0.0):
    doc = copy.deepcopy(doc)
    end = doc["ribbons"][ribbon]["ends"][1]
    p = np.asarray(end["precursor_point"])
    c, s = np.cos(turn), np.sin(turn)
    y, z = p[1] * factor, p[2] * factor
    end["precursor_point"] = [0.0, c * y - s * z, s * y + c * z]
    return doc


def test_unequal_prestrains_are_reported_per_end(star_doc):
    doc = _stretch_end(star_doc, 2, 1.1)
    design = load_design(doc)
    pl = placement(design, build_wedges(design))
    assert not pl.uniform and pl.prestrain is None
    assert "no single uniform prestrain" in pl.note
    eps = {(s.ribbon, s.end): s.prestrain for s in pl.sites}
    base = 25.0 * np.pi / 3 / (25.0 * np.sin(np.pi / 3))
    assert eps[(2, "R")] == pytest.approx(1.1 * base - 1.0, rel=1e-9)
    assert eps[(3, "R")] == pytest.approx(base - 1.0, rel=1e-9)


def test_non_radial_release_is_reported(star_doc):
    doc = _stretch_end(star_doc, 0, 1.0, turn=np.radians(3.0))
    design = load_design(doc)
    pl = placement(design, build_wedges(design))
    assert not pl.uniform
    assert "radius" in pl.note
    site = next(s for s in pl.sites if (s.ribbon, s.end) == (0, "R"))
    assert site.off_radial == pytest.approx(np.radians(3.0), abs=1e-9)


def test_placement_sheet_layers(star_export, star_doc):
    out, _ = star_export
    doc = ezdxf.readfile(out / "placement.dxf")
    assert not doc.audit().has_errors
    msp = doc.modelspace()
    sites = msp.query('LWPOLYLINE[layer=="SITES"]')
    labels = {t.dxf.text.split()[0] for t in msp.query('TEXT[layer=="SITES"]')}
    assert {f"{k}{e}" for k in range(8) for e in "LR"} <= labels
    assert len(msp.query('LWPOLYLINE[layer=="PRECURSOR"]')) >= 1
    polys = [Polygon(np.array(list(p.get_points("xy")))) for p in sites]
    outlines = [o for o in polys if o.area > 1.0]  # not the 0.5 mm^2 end markers
    assert len(outlines) == 16
    # each site holds its precursor end: the wedge goes where the flat end lies
    for r in star_doc["ribbons"]:
        for e in r["ends"]:
            q = Point(np.asarray(e["precursor_point"])[1:])
            assert any(o.buffer(1e-9).contains(q) for o in outlines)
