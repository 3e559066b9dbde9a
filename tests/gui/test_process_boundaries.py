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


def test_quitting_with_unsaved_changes_discarded_prints_nothing(qtbot, settings, tmp_path,
                                                                 monkeypatch, capfd):
    """Quit, answer Discard, and the window goes as main() lets it go: no traceback."""
    import shiboken6
    from gui_helpers import answer_questions
    from PySide6.QtCore import QCoreApplication, QEvent
    from PySide6.QtWidgets import QApplication, QMessageBox

    from studio.gui import core
    from studio.gui.commands import move_point_command
    from studio.gui.main_window import MainWindow

    w = MainWindow(synchronous=True, settings=settings, recovery_path=tmp_path / "r.json",
                   offer_recovery=False)
    w.show()
    qtbot.waitExposed(w)
    w.load_initial("hemisphere")
    moved = core.with_point(w.state.document, 1, 3.0, -12.0)
    w.undo_stack.push(move_point_command(w.state, moved, "A", 1))
    assert not w.undo_stack.isClean()
    asked: list[str] = []
    answer_questions(monkeypatch, QMessageBox.StandardButton.Discard, asked)
    capfd.readouterr()
    assert w.close()
    assert asked, "quitting a changed design did not ask to save it"
    shiboken6.delete(w)  # the end of main(): the window's C++ half goes first
    for _ in range(3):
        QApplication.processEvents()
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    err = capfd.readouterr().err
    assert "already deleted" not in err and "Traceback" not in err, err
