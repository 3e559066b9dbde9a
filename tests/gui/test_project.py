"""Project files: save and reopen, corrupt and newer files, dirty state,
recent files, autosave and recovery after a crash."""

from __future__ import annotations

import json

import pytest
from gui_helpers import answer_questions, record_critical
from PySide6.QtWidgets import QFileDialog, QMessageBox

from studio import workspace


def _moved(w, dy=3.0):
    """Move sample point A by dy mm through the same path a drag takes."""
    y, z = workspace.sample_points(w.state.document).points[1]
    w._drag_started(1)
    w._point_moved(1, y + dy, z)
    w._drag_finished(1)


def test_save_reopen_compare(make_window, tmp_path, monkeypatch):
    w = make_window("hemisphere", solve=False)
    _moved(w)
    assert w.isWindowModified() and "[*]" in w.windowTitle()
    path = tmp_path / "design.json"
    chosen = staticmethod(lambda *a, **k: (str(path), ""))
    monkeypatch.setattr(QFileDialog, "getSaveFileName", chosen)
    w.save_as_action.trigger()
    assert path.exists() and not w.isWindowModified()
    assert w.windowTitle().startswith("design.json")
    saved = w.state.document

    w2 = make_window(None, solve=False)
    monkeypatch.setattr(QFileDialog, "getOpenFileName", chosen)
    w2.open_action.trigger()
    assert workspace.documents_equal(w2.state.document, saved)
    assert w2.state.document == saved
    assert w2.state.path == path
    assert path.resolve() in w2.recent.paths()
    w2._fill_recent()
    assert str(path.resolve()) in [a.text() for a in w2.recent_menu.actions()]


@pytest.mark.parametrize(
    "content, expect",
    [
        ("{ not json", "JSON"),
        (json.dumps({"format": "buckle-studio-project", "version": 99}), "version"),
        (json.dumps({"format": "something else"}), "format"),
    ],
)
def test_corrupt_or_newer_file_shows_message_and_changes_nothing(
    make_window, tmp_path, monkeypatch, content, expect
):
    w = make_window("hemisphere", solve=False)
    _moved(w)
    before, depth = w.state.document, w.undo_stack.count()
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    shown = record_critical(monkeypatch)
    assert not w.open_path(bad)
    assert len(shown) == 1 and "bad.json" in shown[0]
    assert expect.lower() in shown[0].lower()
    assert w.state.document is before
    assert w.undo_stack.count() == depth and w.isWindowModified()
    assert w.state.path is None


def test_prompt_before_losing_changes(make_window, monkeypatch):
    w = make_window("hemisphere", solve=False)
    _moved(w)
    asked = []

    answer_questions(monkeypatch, QMessageBox.StandardButton.Cancel, asked)
    changed = w.state.document
    w.new_action.trigger()
    assert asked and w.state.document is changed  # cancelled: nothing lost
    answer_questions(monkeypatch, QMessageBox.StandardButton.Discard, asked)
    w.new_action.trigger()
    assert w.state.document is not changed and not w.isWindowModified()
    assert w.undo_stack.count() == 0


def test_autosave_and_recovery_after_crash(make_window, tmp_path, monkeypatch):
    recovery = tmp_path / "recovery.json"
    w = make_window("hemisphere", recovery_path=recovery, solve=False)
    _moved(w, dy=4.0)
    w.autosave.save_now()  # what the autosave timer does every minute
    assert recovery.exists()
    edited = w.state.document
    # a crash: the window goes away without its clean exit (which would remove the file)
    text = recovery.read_text()
    w.shutdown()
    recovery.write_text(text)

    monkeypatch.setattr(QMessageBox, "question",
                        staticmethod(lambda *a, **k: QMessageBox.StandardButton.Yes))
    w2 = make_window("hemisphere", recovery_path=recovery, offer_recovery=True, solve=False)
    assert w2.state.document == edited
    assert w2.isWindowModified()


def test_autosave_skips_clean_document(make_window, tmp_path):
    recovery = tmp_path / "recovery.json"
    w = make_window("hemisphere", recovery_path=recovery, solve=False)
    w.autosave.save_now()
    assert not recovery.exists()


def test_autosave_timer_writes_recovery_file(make_window, tmp_path, qtbot):
    recovery = tmp_path / "recovery.json"
    w = make_window("hemisphere", recovery_path=recovery, autosave_ms=50, solve=False)
    _moved(w)
    with qtbot.waitSignal(w.autosave.saved, timeout=5000):
        pass
    wrapper = json.loads(recovery.read_text())
    assert workspace.document_from_json(wrapper["document"]) == w.state.document


def test_keyboard_undo_redo(make_window, qtbot):
    from PySide6.QtCore import Qt

    w = make_window("hemisphere", solve=False)
    before = w.state.document
    _moved(w)
    after = w.state.document
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=5000)  # shortcuts go to the active window
    w.layout_view.setFocus()
    qtbot.keyClick(w.layout_view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.state.document == before
    qtbot.keyClick(w.layout_view, Qt.Key.Key_Z,
                   Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert w.state.document == after


@pytest.mark.timeout(30)
@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_open_a_path_that_is_not_a_regular_file_refuses_at_once(
    make_window, tmp_path, monkeypatch, kind
):
    """File > Open reads through the core's reader: a FIFO or /dev/zero must
    not block the window (read_text() would wait for a writer, or read forever)."""
    import os

    w = make_window("hemisphere", solve=False)
    before = w.state.document
    target = tmp_path / "design.json"
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "device":
        target.symlink_to("/dev/zero")
    else:
        target.mkdir()
    shown = record_critical(monkeypatch)
    assert not w.open_path(target)
    assert len(shown) == 1 and "design.json" in shown[0]
    assert "regular file" in shown[0] or "folder" in shown[0] or "FIFO" in shown[0]
    assert w.state.document is before and w.state.path is None


def test_save_onto_a_folder_is_refused_with_a_message(make_window, tmp_path, monkeypatch):
    w = make_window("hemisphere", solve=False)
    _moved(w)
    folder = tmp_path / "taken.json"
    folder.mkdir()
    shown = record_critical(monkeypatch)
    assert not w.save_to(folder)
    assert len(shown) == 1 and "taken.json" in shown[0]
    assert w.isWindowModified() and w.state.path is None and folder.is_dir()
