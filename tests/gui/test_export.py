"""File > Export: DXF, STL and report written by export_all in a worker."""

from __future__ import annotations

from PySide6.QtWidgets import QFileDialog


def test_export_writes_files_in_background(make_window, qtbot, tmp_path, monkeypatch):
    w = make_window("hemisphere", solve=False)
    out = tmp_path / "fab"
    monkeypatch.setattr(QFileDialog, "getExistingDirectory",
                        staticmethod(lambda *a, **k: str(out)))
    with qtbot.waitSignal(w.exportFinished, timeout=240_000) as done:
        w.export_action.trigger()
    outcome = done.args[0]
    assert outcome.ok, outcome.error
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert any(f.endswith(".dxf") for f in files), files
    assert any(f.endswith(".stl") for f in files), files  # wedges/*.stl
    assert {"report.json", "report.png"} <= files
    assert "exported to" in w.statusBar().currentMessage()
