"""The compute core and the GA's worker processes never load Qt, VTK or pyvista."""

import subprocess
import sys
import textwrap

import pytest

CORE = [
    "studio.geometry",
    "studio.design",
    "studio.mechanics",
    "studio.assembly",
    "studio.optimize",
    "studio.cli",
]
GUI_MODULES = ("PySide6", "pyvistaqt", "vtk", "vtkmodules", "pyvista", "qtpy")


def _loaded_after_import(modules: list[str]) -> list[str]:
    code = textwrap.dedent(
        f"""
        import importlib, pkgutil, sys
        for name in {modules!r}:
            pkg = importlib.import_module(name)
            for info in pkgutil.walk_packages(pkg.__path__, name + "."):
                importlib.import_module(info.name)
        bad = sorted({{m.split(".")[0] for m in sys.modules}} & set({GUI_MODULES!r}))
        print(",".join(bad))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return [m for m in out.stdout.strip().split(",") if m]


def test_every_core_module_imports_without_qt_vtk_or_pyvista():
    assert _loaded_after_import(CORE) == []


def test_the_headless_cli_starts_without_qt():
    code = (
        "import sys; from studio.cli import build_parser; build_parser(); "
        f"print(','.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({GUI_MODULES!r}))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


@pytest.mark.parametrize("contract_tool", ["lint-imports"])
def test_import_contracts_hold(contract_tool):
    import shutil
    from pathlib import Path

    exe = Path(sys.executable).with_name(contract_tool)
    tool = str(exe) if exe.exists() else shutil.which(contract_tool)
    if tool is None:
        pytest.skip("import-linter is not installed (install the [test] extra)")
    root = Path(__file__).resolve().parents[1]
    res = subprocess.run([tool], cwd=root, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
