"""export_all on the three kinds of document, the report files, and `studio export`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import synthetic as sy

from studio.cli import main
from studio.export import DocumentError, ExportOptions, export_all


def test_optimize_result_report(sandwich_export):
    out, summary = sandwich_export
    rep = json.loads((out / "report.json").read_text())
    assert rep["format"] == "buckle-studio-export"
    assert rep["solved"] is True and rep["history"] == 6
    assert rep["errors"] == {"delta_bar": 0.03, "delta_theta": None}
    assert rep["ribbon_errors"]["0"]["delta_e1"] == 0.05
    assert rep["max_strain"] == pytest.approx(0.004)
    assert rep["material"] == {"E": 2500.0, "nu": 0.34}
    assert rep["precursor"]["sandwich"] is True
    for name in rep["files"].values():
        assert (out / name).is_file(), name
    png = (out / "report.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    wedge = rep["wedges"][0]
    assert {"face_angle_deg", "axis", "incline_deg", "twist_deg", "rotation", "flags"} <= set(wedge)


def test_design_and_solve_documents_are_accepted(tmp_path):
    design = sy.design_doc([sy.arc_ribbon()])
    a = export_all(design, tmp_path / "d", ExportOptions(figure=False))
    b = export_all(sy.solve_doc(design), tmp_path / "s", ExportOptions())
    assert a.data["solved"] is False and b.data["solved"] is True
    assert (tmp_path / "s" / "report.png").is_file()
    assert not (tmp_path / "d" / "report.png").exists()


def test_bad_documents_are_refused(tmp_path):
    with pytest.raises(DocumentError):
        export_all({"format": "buckle-studio-design", "ribbons": []}, tmp_path)
    doc = sy.design_doc([sy.arc_ribbon()])
    del doc["ribbons"][0]["precursor"]["outline"]
    with pytest.raises(DocumentError, match="outline"):
        export_all(doc, tmp_path)


def test_cli_writes_files_and_prints_summary(tmp_path, capsys):
    src = tmp_path / "hemi.json"
    src.write_text(json.dumps(sy.star_design(n=4, alpha0=np.pi / 2, name="hemisphere")))
    out = tmp_path / "out"
    rc = main(["export", str(src), "--out", str(out), "--kerf", "0.05", "--lines-arcs",
               "--max-wedge-angle", "80", "--min-thickness", "4", "--no-figure"])
    assert rc == 0
    cap = capsys.readouterr()
    rep = json.loads(cap.out)
    assert rep["precursor"]["kerf"] == 0.05 and rep["precursor"]["lines_arcs"] is True
    assert rep["max_wedge_angle_deg"] == pytest.approx(80.0)
    assert rep["min_thickness"] == 4.0
    assert "flag:" in cap.err and "exceeds the 80.0 deg limit" in cap.err
    assert (out / "precursor.dxf").is_file() and (out / "wedges" / "wedges_bed.stl").is_file()


def test_cli_bad_input_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["export", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("studio export:") and "\n" not in err
    assert main(["export", str(tmp_path / "missing.json"), "--out", str(tmp_path)]) == 2
    assert main(["export", str(bad), "--out", str(tmp_path), "--kerf", "-1"]) == 2


def test_project_file_gets_a_pointer(tmp_path):
    with pytest.raises(DocumentError, match="studio design"):
        export_all({"format": "buckle-studio-project", "design": {}}, tmp_path)
