"""A solve whose strains leave the material's elastic range says so, with the
number, in the result, its JSON and the CLI summary; it is not refused, so the
optimizer can still rank such designs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from studio.assembly.report import solve_document
from studio.assembly.simulate import simulate
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.material import Material
from studio.design.surfaces import resolve_surface


@pytest.fixture(scope="module")
def hemisphere():
    return resolve_surface("hemisphere")


def _sim(surface, thickness, **material):
    design = CentralDesign(surface="hemisphere", thickness=thickness, elements=40,
                           material=Material(**material))
    doc = DesignDocument(design=design)
    sim = simulate(doc, surface=surface)
    return sim, solve_document(doc, sim, surface)


@pytest.mark.timeout(60)
def test_a_thick_ribbon_is_flagged_beyond_polyimide_yield(hemisphere):
    sim, out = _sim(hemisphere, "Ls/40")
    assert sim.max_strain > 0.03
    assert not sim.elastic
    assert out["strain"]["elastic"] is False and out["strain"]["elastic_limit"] == 0.03
    (warning,) = out["warnings"]
    assert f"{100 * sim.max_strain:.3g} %" in warning
    assert "elastic range" in warning and "material.elastic_strain 3 %" in warning
    # the errors are still computed: the optimizer ranks the design
    assert out["errors"]["delta"] is not None


@pytest.mark.timeout(60)
def test_the_limit_is_a_material_setting(hemisphere):
    sim, out = _sim(hemisphere, "Ls/40", elastic_strain=0.1)
    assert sim.elastic and out["warnings"] == []
    assert out["strain"]["elastic_limit"] == 0.1


@pytest.mark.timeout(60)
def test_the_default_design_stays_elastic(hemisphere):
    sim, out = _sim(hemisphere, "Ls/900")
    assert sim.max_strain < 0.03 and sim.elastic and out["warnings"] == []


@pytest.mark.timeout(120)
def test_the_cli_summary_prints_the_warning():
    res = subprocess.run(
        [sys.executable, "-m", "studio", "solve", "hemisphere", "--thickness", "Ls/40",
         "--elements", "40"],
        capture_output=True, text=True, timeout=120,
    )
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1 and "leaves the elastic range" in lines[0]
