"""The hemisphere's platform.stl through the lab's own tools, where this
machine has them (Debian's admesh and prusa-slicer): admesh finds nothing to
fix, PrusaSlicer reads one manifold part and slices it to G-code."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest


@pytest.mark.skipif(shutil.which("admesh") is None, reason="admesh is not installed")
def test_admesh_finds_nothing_to_fix(hemisphere_export):
    out, summary = hemisphere_export
    run = subprocess.run(["admesh", str(out / "platform.stl")], capture_output=True,
                         text=True, timeout=120, check=True)
    counts = {k.strip(): float(v) for k, v in
              re.findall(r"^([A-Za-z ]+?)\s*:\s*([-\d.]+)", run.stdout, re.MULTILINE)}
    assert counts["Number of parts"] == 1
    for key in ("Degenerate facets", "Edges fixed", "Facets removed", "Facets added",
                "Facets reversed", "Backwards edges", "Normals fixed"):
        assert counts[key] == 0, key
    volume = float(re.search(r"Volume\s*:\s*([\d.]+)", run.stdout).group(1))
    assert volume == pytest.approx(summary.data["platform"]["volume"], rel=1e-5)


@pytest.mark.skipif(shutil.which("prusa-slicer") is None, reason="prusa-slicer is not installed")
def test_prusaslicer_slices_it(hemisphere_export, tmp_path):
    out, _ = hemisphere_export
    info = subprocess.run(["prusa-slicer", "--info", str(out / "platform.stl")],
                          capture_output=True, text=True, timeout=300, check=True).stdout
    assert re.search(r"^manifold = yes$", info, re.MULTILINE), info
    assert re.search(r"^number_of_parts =\s*1$", info, re.MULTILINE), info
    gcode = tmp_path / "platform.gcode"
    subprocess.run(["prusa-slicer", "--export-gcode", str(out / "platform.stl"),
                    "--output", str(gcode)], capture_output=True, text=True, timeout=300,
                   check=True)
    used = re.search(r"filament used \[cm3\] = ([\d.]+)", gcode.read_text())
    assert used and float(used.group(1)) > 1.0
