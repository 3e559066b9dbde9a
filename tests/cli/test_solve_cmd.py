"""`studio solve` end to end: the document an independent FE code re-solves."""

import json
import subprocess
import sys

import numpy as np
import pytest

from studio.cli import main


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("solve") / "hemi.json"
    assert main(["solve", "hemisphere", "--elements", "30", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_solve_document_holds_the_assembled_shape_and_errors(solved):
    assert solved["format"] == "buckle-studio-solve"
    assert len(solved["ribbons"]) == 8
    asm = np.array(solved["ribbons"][0]["assembled"]["points"])
    assert asm.shape == (31, 3)
    assert asm[1:-1, 0].min() > 0.0
    tri = np.array(solved["ribbons"][0]["assembled"]["triads"])
    assert np.allclose(np.einsum("nji,njk->nik", tri, tri), np.eye(3), atol=1e-9)
    assert solved["stability"]["stable"] is True
    assert 0.0 < solved["errors"]["delta"] < 1.0
    assert solved["strain"]["max"] > 0.0
    assert len(solved["solver"]["load_factors"]) == len(solved["solver"]["iterations"])


def test_solve_document_holds_the_frame_model(solved):
    m = solved["model"]
    nodes = np.array(m["nodes"])
    elements = np.array(m["elements"])
    assert nodes.shape == (31, 3) and elements.shape == (30, 2)
    assert np.allclose(nodes[:, 0], 0.0)  # the flat precursor on the platform
    # the precursor nodes of ribbon 0 are the model's nodes
    assert np.allclose(nodes, solved["ribbons"][0]["precursor"]["points"])
    for key in ("E", "G", "A", "I_weak", "I_strong", "J"):
        assert len(m["sections"][key]) == 30
    t = solved["ribbons"][0]["thickness"]
    A = np.array(m["sections"]["A"])
    Iw = np.array(m["sections"]["I_weak"])
    assert np.allclose(Iw, A * t**2 / 12)
    assert [s["node"] for s in m["supports"]] == [0, 30]
    # supports move the precursor ends onto the target ends
    for s, end in zip(m["supports"], solved["ribbons"][0]["ends"], strict=True):
        moved = nodes[s["node"]] + np.array(s["displacement"])
        assert np.allclose(moved, end["target_point"], atol=1e-9)


def test_bad_input_is_one_line_on_stderr():
    res = subprocess.run(
        [sys.executable, "-m", "studio", "solve", "hemisphere", "--point", "40,0"],
        capture_output=True, text=True,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "outside D" in lines[0]
    res = subprocess.run(
        [sys.executable, "-m", "studio", "solve", "no-such-surface"], capture_output=True, text=True
    )
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
