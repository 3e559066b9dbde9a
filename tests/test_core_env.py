"""The core environment (scripts/core-tests.sh, STUDIO_CORE_ENV=1) really has
no GUI stack, and the core works in it: the promise GA and cluster workers
rely on. Elsewhere these tests are skipped (the full environment has Qt)."""

import importlib.util
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("STUDIO_CORE_ENV") != "1",
                                reason="only in the Qt-free core environment")

GUI = ("PySide6", "vtkmodules", "vtk", "pyvista", "pyvistaqt")


@pytest.mark.parametrize("name", GUI)
def test_the_gui_stack_is_not_installed(name):
    assert importlib.util.find_spec(name) is None


def test_the_command_line_solves_without_the_gui_stack(tmp_path):
    out = tmp_path / "solve.json"
    run = subprocess.run([sys.executable, "-m", "studio", "solve", "hemisphere",
                          "--json", str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0


def test_the_gui_command_says_what_is_missing():
    run = subprocess.run([sys.executable, "-m", "studio", "gui", "hemisphere"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode != 0
    assert "Traceback" not in run.stderr
    assert "gui" in run.stderr.lower()
