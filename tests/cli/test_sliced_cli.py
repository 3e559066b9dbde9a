"""A sliced framework from the command line: a preset (the arch, eq. 25) and
an open surface typed by the user (not a preset) design, solve, optimize
and export; the refusals are one line."""

import json

import numpy as np
import pytest

from studio.assembly.simulate import simulate
from studio.cli import main
from studio.design.document import DesignDocument, read_project
from studio.design.sliced import SlicedDesign

#: a saddle: arches along Z onto the plane at z = +-20 mm, rises along Y to
#: its free edges y = +-15 mm (both mirrors)
SADDLE = {"kind": "explicit", "f": "0.6*(1 - z^2)*(1 + 0.3*y^2)",
          "y_range": [-0.75, 0.75], "z_range": [-1, 1], "scale": 20.0, "name": "saddle"}


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    path = tmp_path_factory.mktemp("saddle") / "saddle.project.json"
    doc = DesignDocument(design=SlicedDesign(surface=SADDLE, n_slices=5, elements=24))
    path.write_text(doc.to_json())
    return path


@pytest.fixture(scope="module")
def solved(project):
    out = project.with_name("saddle.solve.json")
    assert main(["solve", str(project), "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_design_arch_names_the_sliced_strategy(capsys, tmp_path):
    out = tmp_path / "arch.design.json"
    assert main(["design", "arch", "--elements", "24"]) == 0
    assert "sliced strategy on arch" in capsys.readouterr().out
    assert main(["design", "arch", "--elements", "24", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["strategy"]["name"] == "sliced" and doc["strategy"]["n_slices"] == 7
    assert len(doc["ribbons"]) == 8 and len(doc["joints"]) == 7
    assert doc["ribbons"][7]["ends"] == []


def test_solve_writes_every_ribbon_the_joints_and_the_whole_model(solved):
    assert solved["strategy"]["name"] == "sliced"
    assert len(solved["ribbons"]) == 6
    m = solved["model"]
    assert len(m["nodes"]) == 6 * 25 - 5  # each joint node shared by a slice and the connector
    assert len(m["supports"]) == 10  # the slices' ends; the connector is bonded nowhere
    assert [j["name"] for j in solved["joints"]] == ["M1", "M2", "M3", "M4", "M5"]
    per = [r["errors"]["delta"] for r in solved["ribbons"]]
    assert solved["errors"]["delta"] == pytest.approx(np.mean(per), rel=1e-12)
    for rib in solved["ribbons"]:
        asm = np.array(rib["assembled"]["points"])
        assert asm[1:-1, 0].min() > 0.0  # buckled up, off the platform
    # the saddle is symmetric about y = 0: slices 1 and 5 mirror each other
    assert per[0] == pytest.approx(per[4], rel=1e-6)


def test_optimize_and_export_the_typed_open_surface(project, tmp_path):
    res = tmp_path / "opt.json"
    best = tmp_path / "best.project.json"
    assert main(["optimize", str(project), "--population", "4", "--generations", "1",
                 "--workers", "1", "--widths", "--quiet", "--json", str(res),
                 "--save-best", str(best)]) == 0
    out = json.loads(res.read_text())
    again = simulate(read_project(best))
    assert again.errors.delta == pytest.approx(out["best"]["evaluation"]["fitness"], rel=1e-9)
    assert out["names"][0] == "S1.A1.s" and "C.w1" in out["names"]
    folder = tmp_path / "fab"
    assert main(["export", str(res), "--out", str(folder), "--no-figure"]) == 0
    assert (folder / "precursor.dxf").is_file()
    assert len(list((folder / "wedges").glob("wedge_*.stl"))) == 10  # two per slice


def test_a_surface_that_never_meets_the_plane_is_refused_in_one_line(capsys, tmp_path):
    # eq. 27 as printed, without its preset's plane x = 0.5, floats above the platform
    from studio.geometry.presets import preset_info

    printed = {k: v for k, v in dict(preset_info("general-27").spec).items() if k != "plane"}
    path = tmp_path / "eq27-printed.project.json"
    path.write_text(DesignDocument(design=SlicedDesign(surface=printed)).to_json())
    assert main(["design", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert "never meets the assembly plane x = 0" in err and "mm above it" in err
