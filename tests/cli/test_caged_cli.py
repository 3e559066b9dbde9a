"""A caged surface typed by the user (not a preset): design, solve, optimize
and export from the command line."""

import json

import numpy as np
import pytest

from studio.assembly.simulate import simulate
from studio.cli import main
from studio.design.caged import CagedDesign
from studio.design.document import DesignDocument, read_project

#: an egg-shaped dome (mirror y -> -y only): no preset, not a surface of revolution
EGG = {"kind": "implicit", "F": "x^2/4 + y^2/9 + (z^2/25)*(1 + 0.3*z/5) - 1",
       "side": "x > 0", "scale": 5.0}


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    path = tmp_path_factory.mktemp("egg") / "egg.project.json"
    doc = DesignDocument(design=CagedDesign(surface=EGG, n_ribbons=4, elements=24))
    path.write_text(doc.to_json())
    return path


@pytest.fixture(scope="module")
def solved(project):
    out = project.with_name("egg.solve.json")
    assert main(["solve", str(project), "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_the_typed_surface_has_one_mirror_and_its_own_variables(project):
    from studio.design.caged import detect_mirrors
    from studio.design.strategy import strategy_of
    from studio.design.surfaces import resolve_surface

    doc = DesignDocument.from_json(project.read_text())
    surface = resolve_surface(doc.design.surface)
    assert detect_mirrors(surface) == ("y",)
    space = strategy_of(doc.design).variables(doc.design, surface, widths=True)
    # 4 ribbons x 8 points / 2 mirror images: 8 ends + 8 inner points
    assert sum(n.endswith(".s") for n in space.names) == 16  # every point's place in its sector
    assert sum(n.endswith(".r") for n in space.names) == 8  # inner points' distance from O
    assert sum(n.endswith((".w1", ".w2")) for n in space.names) == 2 * 3  # ribbons 1, 3, {2, 4}


def test_solve_writes_every_ribbon_and_the_whole_model(solved):
    assert solved["strategy"]["name"] == "caged"
    assert len(solved["ribbons"]) == 4
    m = solved["model"]
    assert len(m["nodes"]) == 4 * 25 - 3  # one shared joint node
    assert len(m["supports"]) == 8
    assert solved["solver"]["solved_ribbons"] == [0, 1, 2, 3]
    per = [r["errors"]["delta"] for r in solved["ribbons"]]
    assert solved["errors"]["delta"] == pytest.approx(np.mean(per), rel=1e-12)
    joint = solved["joints"][0]
    assert [mm["ribbon"] for mm in joint["members"]] == [0, 1, 2, 3]
    for rib in solved["ribbons"]:
        asm = np.array(rib["assembled"]["points"])
        assert asm[1:-1, 0].min() > 0.0  # buckled up, off the platform


def test_optimize_and_export_the_typed_framework(project, tmp_path):
    res = tmp_path / "opt.json"
    best = tmp_path / "best.project.json"
    assert main(["optimize", str(project), "--population", "4", "--generations", "1",
                 "--workers", "1", "--quiet", "--json", str(res), "--save-best", str(best)]) == 0
    out = json.loads(res.read_text())
    # the saved project re-solves to the optimizer's best
    again = simulate(read_project(best))
    assert again.errors.delta == pytest.approx(out["best"]["evaluation"]["fitness"], rel=1e-9)
    assert out["names"][0].startswith("R1.")
    assert out["solve"]["strategy"]["name"] == "caged"
    assert 0.0 < out["solve"]["errors"]["delta"] < 1.0
    folder = tmp_path / "fab"
    assert main(["export", str(res), "--out", str(folder), "--no-figure"]) == 0
    assert (folder / "precursor.dxf").is_file()
    assert len(list((folder / "wedges").glob("*.stl"))) >= 8


def test_a_cli_point_override_is_refused_for_a_caged_design(project, capsys):
    assert main(["design", str(project), "--point", "1,2"]) != 0
    assert "caged" in capsys.readouterr().err
