"""`studio compare SCAN DESIGN_OR_RESULT` end to end, from a solve result and
from a project file solved first; refusals in one line."""

import dataclasses
import json
import re

import numpy as np
import pytest
import trimesh

from studio.assembly.compare import ribbon_triangles
from studio.cli import main
from studio.design.document import load_source


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare")
    doc = load_source("hemisphere")
    doc = dataclasses.replace(doc, design=dataclasses.replace(doc.design, elements=20))
    project = tmp / "hemi.project.json"
    project.write_text(doc.to_json())
    solved = tmp / "hemi.solve.json"
    assert main(["solve", str(project), "--json", str(solved)]) == 0
    result = json.loads(solved.read_text())
    mesh = trimesh.Trimesh(**trimesh.triangles.to_kwargs(ribbon_triangles(result)))
    R = trimesh.transformations.rotation_matrix(0.3, [0.0, 1.0, 1.0])
    R[:3, 3] = [2.0, -3.0, 1.0]
    mesh.apply_transform(R)
    scan = tmp / "scan.stl"
    mesh.export(scan)
    return {"tmp": tmp, "project": project, "solved": solved, "scan": scan, "motion": R}


def _check_recovered(out, motion):
    a = out["alignment"]
    R = np.array(a["rotation"])
    t = np.array(a["translation"])
    assert np.allclose(R @ motion[:3, :3], np.eye(3), atol=1e-6)
    assert np.allclose(R @ motion[:3, 3] + t, 0.0, atol=1e-5)


def test_compare_a_solve_result_writes_the_figures(files, capsys):
    out_path = files["tmp"] / "cmp.json"
    assert main(["compare", str(files["scan"]), str(files["solved"]),
                 "--json", str(out_path), "--points", "3000"]) == 0
    out = json.loads(out_path.read_text())
    assert out["format"] == "buckle-studio-compare" and out["points"] == 3000
    _check_recovered(out, files["motion"])
    for key in ("distance_to_design", "distance_to_target"):
        assert set(out[key]) >= {"rms", "p95", "max"}
    assert out["distance_to_design"]["max"] < 1e-5
    assert out["distance_to_target"]["rms"] > 0.1
    assert 0.0 < out["delta_C"] < 0.1 and out["delta_C_model"] > 0.0
    assert len(out["ribbons"]) == 8
    assert "wrote" in capsys.readouterr().err


def test_compare_a_project_solves_it_first_and_prints_a_summary(files, capsys):
    assert main(["compare", str(files["scan"]), str(files["project"]), "--points", "2000"]) == 0
    text = capsys.readouterr().out
    assert "rotation 0.3 rad" in text
    assert "distance to the design: RMS" in text and "delta_C from the scan" in text


@pytest.mark.parametrize("name, text, match", [
    ("empty.xyz", "", "empty"),
    ("absent.ply", None, "no such file"),
    ("bad.stl", "no mesh", "holds no geometry|cannot read"),
])
def test_bad_scans_are_refused_in_one_line(files, capsys, name, text, match):
    scan = files["tmp"] / name
    if text is not None:
        scan.write_text(text)
    assert main(["compare", str(scan), str(files["solved"])]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("studio compare: scan ") and len(err.splitlines()) == 1
    assert re.search(match, err)


def test_bad_designs_and_far_scans_are_refused_in_one_line(files, capsys):
    notjson = files["tmp"] / "notjson.json"
    notjson.write_text("{")
    assert main(["compare", str(files["scan"]), str(notjson)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    other = files["tmp"] / "other.json"
    other.write_text(json.dumps({"format": "something-else"}))
    assert main(["compare", str(files["scan"]), str(other)]) == 2
    assert "neither a solve document nor a project file" in capsys.readouterr().err
    tiny = files["tmp"] / "tiny.xyz"
    np.savetxt(tiny, trimesh.load(files["scan"]).sample(2000) / 25.4)
    assert main(["compare", str(tiny), str(files["solved"])]) == 2
    err = capsys.readouterr().err.strip()
    assert "does not overlap the design" in err and len(err.splitlines()) == 1
    assert main(["compare", str(files["scan"]), str(files["solved"]), "--points", "3"]) == 2
    assert "--points 3" in capsys.readouterr().err


def test_scan_out_writes_the_aligned_scan_coloured_by_distance(files):
    ply = files["tmp"] / "aligned.ply"
    cmp_json = files["tmp"] / "cmp2.json"
    assert main(["compare", str(files["scan"]), str(files["solved"]), "--points", "2000",
                 "--scan-out", str(ply), "--colour", "target", "--json", str(cmp_json)]) == 0
    cloud = trimesh.load(ply)
    raw = cloud.metadata["_ply_raw"]["vertex"]["data"]
    out = json.loads(cmp_json.read_text())
    # the points are in the design's frame: on the ribbons, off the target
    assert len(cloud.vertices) == 2000
    assert float(np.max(raw["distance_design"])) < 1e-3
    assert float(np.sqrt(np.mean(raw["distance_target"].astype(float) ** 2))) == pytest.approx(
        out["distance_to_target"]["rms"], rel=1e-4)
    # coloured by the target distance: the farthest point is the reddest
    far = int(np.argmax(raw["distance_target"]))
    assert raw["red"][far] == 255 and raw["blue"][far] == 0
    # and it is a scan itself: read back, it needs no motion
    assert main(["compare", str(ply), str(files["solved"]), "--json", str(cmp_json)]) == 0
    assert json.loads(cmp_json.read_text())["alignment"]["angle"] < 1e-4
    assert main(["compare", str(files["scan"]), str(files["solved"]),
                 "--scan-out", str(files["tmp"] / "aligned.stl")]) == 2
