"""``studio design``: runs on every preset, writes the documented JSON, and
fails on bad input with one line on stderr and exit status 2."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from studio.cli import main
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument


@pytest.mark.parametrize("preset", ["hemisphere", "paraboloid", "sinusoid", "drum"])
def test_summary_on_every_preset(preset, capsys):
    assert main(["design", preset, "--elements", "20"]) == 0
    out = capsys.readouterr().out
    assert f"central strategy on {preset}" in out
    assert "end L: U =" in out and "end R: U =" in out and "incline" in out


def test_json_document(tmp_path, capsys):
    out = tmp_path / "d.json"
    argv = ["design", "hemisphere", "--json", str(out), "--point", "0,-12.5", "--ribbons", "4",
            "--elements", "30", "--widths", "0.5,0.8", "--central-fraction", "0.06",
            "--thickness", "Ls/1000"]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "buckle-studio-design" and doc["version"] == 1
    assert doc["units"] == {"length": "mm", "force": "N", "stress": "MPa", "angle": "rad"}
    assert doc["strategy"]["n_ribbons"] == 4 and doc["strategy"]["widths"] == [0.5, 0.8]
    assert doc["material"] == {"E": 2500.0, "nu": 0.34}
    assert len(doc["ribbons"]) == 4
    r = doc["ribbons"][1]
    assert r["index"] == 1 and r["angle"] == pytest.approx(math.pi / 4)
    assert r["length"] == pytest.approx(math.pi * 25.0, rel=1e-9)
    assert r["thickness"] == pytest.approx(math.pi * 25.0 / 1000, rel=1e-9)
    assert len(r["S"]) == 31
    for key in ("points", "e1", "e2", "e3", "e1_star"):
        assert np.shape(r["target"][key]) == (31, 3)
    for key in ("theta", "kappa1", "kappa1_star"):
        assert np.shape(r["target"][key]) == (31,)
    for key in ("points", "E1", "E2", "E3"):
        assert np.shape(r["precursor"][key]) == (31, 3)
    assert np.shape(r["precursor"]["outline"]["left"]) == (601, 3)
    assert np.allclose(np.array(r["width"])[[0, -1]], 0.5 * np.array(r["width_full"])[[0, -1]])
    names = [e["name"] for e in r["ends"]]
    assert names == ["L", "R"]
    e = r["ends"][1]
    assert e["node"] == 30 and e["incline"] == pytest.approx(math.pi / 2)
    # ribbon 1 is turned by pi/4: its R end target sits on the rim at angle pi/2 + pi/4
    assert np.allclose(e["target_point"], [0.0, 25 * math.cos(0.75 * math.pi),
                                           25 * math.sin(0.75 * math.pi)], atol=1e-9)
    assert set(e) == {"name", "node", "S", "target_point", "precursor_point", "displacement",
                      "rotation", "axis", "incline", "twist"}


def test_project_file(tmp_path, capsys):
    project = tmp_path / "p.json"
    design = CentralDesign(surface="drum", points=((4.0, -10.0),), elements=24)
    project.write_text(DesignDocument(design=design).to_json())
    assert main(["design", str(project), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["strategy"]["points"] == [[4.0, -10.0]]
    assert len(doc["ribbons"][0]["S"]) == 25


@pytest.mark.parametrize(
    "argv, message",
    [
        (["design", "nosuch"], "unknown preset 'nosuch'"),
        (["design", "hemisphere", "--point", "30,0"], "sample point A (30, 0) lies outside D"),
        (["design", "hemisphere", "--point", "1;2"], "--point must be two numbers"),
        (["design", "hemisphere", "--widths", "2,3"], "widths must be (w1, w2) in [0.05, 1]"),
        (["design", "hemisphere", "--thickness", "thick"], "thickness must be"),
        (["design", "missing-file.json"], "cannot read missing-file.json"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("studio design: ")


def test_malformed_project(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "buckle-studio-project", "version": 7}')
    assert main(["design", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "version 7 is newer" in err


def test_negative_point_coordinates(capsys):
    # "-5,-12" must reach --point, not be taken for an option
    assert main(["design", "hemisphere", "--point", "-5,-12", "2,-5", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["strategy"]["points"] == [[-5.0, -12.0], [2.0, -5.0]]
