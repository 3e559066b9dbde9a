"""What runs in child processes must start without Qt or VTK."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def test_live_solve_modules_import_no_qt():
    code = (
        "import sys, studio.gui.live, studio.workspace;"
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

    from studio import workspace
    from studio.gui.commands import move_point_command
    from studio.gui.main_window import MainWindow

    w = MainWindow(synchronous=True, settings=settings, recovery_path=tmp_path / "r.json",
                   offer_recovery=False)
    w.show()
    qtbot.waitExposed(w)
    w.load_initial("hemisphere")
    moved = workspace.with_point(w.state.document, 1, 3.0, -12.0)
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


def _children(pid: int) -> dict[int, str]:
    """{pid: command line} of the live processes whose parent is ``pid`` (from /proc)."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                found[int(stat.parent.name)] = cmd
        except (OSError, IndexError, ValueError):  # the process ended while being read
            continue
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"  # a zombie has ended; only its parent's wait is missing


def _kill_and_watch_children(tmp_path: Path, argv: list[str], ready) -> None:
    """Run ``argv``; once ``ready(children)``, SIGKILL it: its children must end in 5 s."""
    env = dict(os.environ, QT_QPA_PLATFORM="xcb", XDG_CONFIG_HOME=str(tmp_path / "config"),
               XDG_DATA_HOME=str(tmp_path / "data"), XDG_CACHE_HOME=str(tmp_path / "cache"))
    log_path = tmp_path / "process.log"
    log = log_path.open("wb")
    proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    children: dict[int, str] = {}
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            children = _children(proc.pid)
            if ready(children):
                break
            time.sleep(0.2)
        assert proc.poll() is None, log_path.read_text()
        assert ready(children), f"the expected children did not start in 120 s: {children}"
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(p) for p in children):
            time.sleep(0.1)
        left = {p: c for p, c in children.items() if _alive(p)}
        assert not left, f"still running 5 s after {argv[2:4]} was killed: {left}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        for pid in children:  # never leave them to the next test, whatever failed
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        log.close()


def _spawned(children: dict[int, str]) -> int:
    return sum("spawn_main" in c for c in children.values())


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


@needs_proc
def test_children_end_when_the_studio_is_killed(tmp_path):
    """SIGKILL the studio: its live-solve child and the resource tracker go too."""
    _kill_and_watch_children(
        tmp_path, [sys.executable, "-m", "studio", "gui", "hemisphere"],
        lambda ch: _spawned(ch) >= 1 and any("resource_tracker" in c for c in ch.values()))


@needs_proc
def test_optimizer_workers_end_when_the_optimizer_is_killed(tmp_path):
    """SIGKILL ``studio optimize --workers 2`` mid-run: both workers go too."""
    _kill_and_watch_children(
        tmp_path, [sys.executable, "-m", "studio", "optimize", "hemisphere", "--workers", "2",
                   "--population", "12", "--generations", "50", "--quiet"],
        lambda ch: _spawned(ch) >= 2)
