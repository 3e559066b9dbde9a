"""``studio gui BAD --screenshot x.png`` never waits for a click: one line, non-zero exit.

Each case runs the real command in a subprocess with a timeout: a modal
dialog (what used to happen) would make it time out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from studio.design.document import load_source

TIMEOUT_S = 90


def _good_json() -> str:
    return load_source("hemisphere").to_json()


def _bad_files(tmp: Path) -> dict[str, Path]:
    good = _good_json()
    files = {
        "truncated": good[: len(good) // 2],
        "empty": "",
        "newer version": json.dumps({**json.loads(good), "version": 99}),
        "not a project": json.dumps({"hello": "world"}),
        "injected expression": good.replace('"hemisphere"',
                                            '{"kind": "explicit", "f": "__import__(\'os\')"}'),
    }
    paths = {}
    for name, text in files.items():
        path = tmp / f"{name.replace(' ', '_')}.json"
        path.write_text(text, encoding="utf-8")
        paths[name] = path
    binary = tmp / "binary.json"
    binary.write_bytes(bytes(range(256)) * 4)
    paths["binary"] = binary
    latin1 = tmp / "latin1.json"
    latin1.write_bytes(good.replace('"hemisphere"', '"hémisphère"').encode("latin-1"))
    paths["latin-1"] = latin1
    utf16 = tmp / "utf16.json"
    utf16.write_bytes(good.encode("utf-16"))
    paths["UTF-16"] = utf16
    paths["missing"] = tmp / "no-such-design.json"
    folder = tmp / "folder.json"
    folder.mkdir()
    paths["a folder"] = folder
    if hasattr(os, "mkfifo"):
        fifo = tmp / "fifo.json"
        os.mkfifo(fifo)
        paths["a FIFO"] = fifo
    return paths


def _run(tmp_path: Path, target: str, shot: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, QT_QPA_PLATFORM=os.environ.get("QT_QPA_PLATFORM", "xcb"),
               XDG_CONFIG_HOME=str(tmp_path / "config"), XDG_DATA_HOME=str(tmp_path / "data"))
    return subprocess.run(
        [sys.executable, "-m", "studio", "gui", target, "--screenshot", str(shot)],
        capture_output=True, text=True, timeout=TIMEOUT_S, env=env, stdin=subprocess.DEVNULL,
    )


def test_every_bad_file_exits_with_one_line_and_no_screenshot(tmp_path):
    bad = _bad_files(tmp_path)
    for kind, path in bad.items():
        shot = tmp_path / f"shot-{path.stem}.png"
        try:
            done = _run(tmp_path, str(path), shot)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{kind}: studio gui --screenshot still running after {TIMEOUT_S} s")
        lines = done.stderr.strip().splitlines()
        assert done.returncode != 0, f"{kind}: exit status 0; stderr {done.stderr!r}"
        assert len(lines) == 1, f"{kind}: not one line on stderr: {done.stderr!r}"
        assert lines[0].startswith("studio: "), f"{kind}: {lines[0]!r}"
        assert "Traceback" not in done.stderr and "Error:" not in lines[0][:40], \
            f"{kind}: {lines[0]!r}"
        assert path.name in lines[0] or "project" in lines[0], \
            f"{kind}: the message does not name the file: {lines[0]!r}"
        assert not shot.exists(), f"{kind}: a screenshot was written for a file never opened"


def test_unknown_preset_exits_with_one_line_naming_the_known_ones(tmp_path):
    done = _run(tmp_path, "no-such-preset", tmp_path / "x.png")
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("studio: "), done.stderr
    assert "hemisphere" in lines[0], lines[0]


def test_a_bad_file_in_the_window_opens_the_hemisphere_behind_one_message(
        make_window, monkeypatch, tmp_path):
    """What ``studio gui BAD.json`` does without --screenshot, driven in-process."""
    from PySide6.QtWidgets import QMessageBox

    from studio import workspace
    from studio.gui import app

    shown: list[str] = []
    monkeypatch.setattr(QMessageBox, "warning",
                        staticmethod(lambda *args, **kwargs: shown.append(args[2])))
    bad = tmp_path / "truncated.json"
    bad.write_text(_good_json()[:40], encoding="utf-8")
    doc, problem = app.open_target(str(bad))
    assert doc is None and problem and "\n" not in problem and bad.name in problem
    missing = tmp_path / "missing.json"
    _, gone = app.open_target(str(missing))
    assert gone and missing.name in gone and "\n" not in gone

    w = make_window(None)
    app.show_problem(w, str(bad), problem)
    assert w._last_result is not None and w._last_result.ribbons, "no shape behind the message"
    assert workspace.documents_equal(w.state.document, workspace.preset_document("hemisphere"))
    assert w.state.path is None  # the bad file is not the window's file
    from PySide6.QtCore import QCoreApplication
    QCoreApplication.processEvents()
    assert len(shown) == 1 and bad.name in shown[0] and problem in shown[0]
    kept = [e for e in w.messages.entries if e.level == "error" and bad.name in e.text]
    assert kept and problem in kept[0].details, "the problem is not kept in Messages"
