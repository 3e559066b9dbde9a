"""Fixtures of the GUI tests: a real window, isolated settings, leak checks.

``make_window`` opens a real MainWindow (live solve synchronous unless asked
otherwise) and, after the test, closes it and fails the test if it leaked a
top-level window, a running thread or an active timer (napari's
``make_napari_viewer``, pyvistaqt's ``check_gc``). Modal dialogs that a test
did not patch fail the test instead of blocking it.
"""

from __future__ import annotations

import threading

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from PySide6.QtCore import QCoreApplication, QEvent, QSettings, QStandardPaths, QTimer
from PySide6.QtWidgets import QApplication, QFileDialog, QMessageBox


def pytest_collection_modifyitems(items):
    for item in items:
        if "tests/gui" in str(item.fspath):
            item.add_marker(pytest.mark.gui)


@pytest.fixture(autouse=True)
def _isolated_qt(qapp, monkeypatch):
    """Test-mode standard paths and fail-fast modal dialogs."""
    QCoreApplication.setOrganizationName("BuckleStudioTests")
    QCoreApplication.setApplicationName("Buckle Studio Tests")
    QStandardPaths.setTestModeEnabled(True)

    def unexpected(name):
        def dialog(*args, **kwargs):
            raise AssertionError(f"unexpected modal dialog {name}: {args[1:3]}")
        return staticmethod(dialog)

    for name in ("question", "critical", "warning", "information"):
        monkeypatch.setattr(QMessageBox, name, unexpected(f"QMessageBox.{name}"))
    for name in ("getOpenFileName", "getSaveFileName", "getExistingDirectory"):
        monkeypatch.setattr(QFileDialog, name, unexpected(f"QFileDialog.{name}"))
    yield


@pytest.fixture
def settings(tmp_path):
    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


def _flush_deletes() -> None:
    for _ in range(3):
        QApplication.processEvents()
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)


@pytest.fixture
def make_window(qtbot, tmp_path, settings):
    """Factory of real main windows; the teardown checks for leaks."""
    from studio.gui.main_window import MainWindow
    from studio.gui.workers import running_threads

    before_widgets = set(QApplication.topLevelWidgets())
    before_threads = set(threading.enumerate())
    windows: list[MainWindow] = []

    def make(target: str | None = "hemisphere", *, synchronous: bool = True, **kwargs):
        kwargs.setdefault("recovery_path", tmp_path / "recovery.json")
        kwargs.setdefault("offer_recovery", False)
        w = MainWindow(synchronous=synchronous, settings=settings, **kwargs)
        windows.append(w)
        w.show()
        qtbot.waitExposed(w)
        if target is not None:
            w.load_initial(target)
        return w

    yield make

    timers: list[QTimer] = []
    for w in windows:
        timers += w.findChildren(QTimer)
        w.undo_stack.setClean()
        w.setWindowModified(False)
        w.shutdown()
        w.close()
        w.deleteLater()
    active = [t.objectName() or repr(t) for t in timers if _alive(t) and t.isActive()]
    _flush_deletes()
    leaked_threads = running_threads()
    assert not leaked_threads, f"threads still running: {[t.objectName() for t in leaked_threads]}"
    py_threads = [
        t for t in threading.enumerate()
        if t not in before_threads and t.is_alive() and not t.daemon
    ]
    assert not py_threads, f"python threads left running: {py_threads}"
    assert not active, f"timers left running: {active}"
    leaked = [
        w for w in QApplication.topLevelWidgets()
        if w not in before_widgets and _alive(w) and w.isVisible()
    ]
    assert not leaked, f"top-level windows left open: {[type(w).__name__ for w in leaked]}"


def _alive(obj) -> bool:
    import shiboken6

    return shiboken6.isValid(obj)
