"""What runs in child processes must start without Qt or VTK."""

from __future__ import annotations

import subprocess
import sys


def test_live_solve_modules_import_no_qt():
    code = (
        "import sys, studio.gui.live, studio.gui.core, studio.gui.model;"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('PySide6', 'vtkmodules', 'vtk', 'pyvista', 'pyvistaqt', 'shiboken6')];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
