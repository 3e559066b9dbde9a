"""File > Export: DXF, STL and report written by export_all in a worker."""

from __future__ import annotations

import json

from PySide6.QtWidgets import QFileDialog

from studio.gui import core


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
    # the flags export_all raised are kept in Messages, each naming its wedge(s)
    flags = list(outcome.result.flags)
    report = json.loads((out / "report.json").read_text())
    entries = w.messages.find("export")
    assert entries and list(entries[-1].details) == flags
    if flags:
        assert entries[-1].level == "warning"
        assert core.flag_summary(flags) in w.statusBar().currentMessage()
        assert all("wedge" in f or "prestrain" in f or "site" in f for f in flags)
        named = {wd["name"] for wd in report["wedges"]}
        assert any(name in " ".join(flags) for name in named)
    else:
        assert "no problems flagged" in w.statusBar().currentMessage()


def test_flag_summary_counts_each_kind():
    flags = [f"wedge {i}L: face at 41.0 deg exceeds the 35.0 deg limit" for i in range(16)]
    flags += [f"wedges {i}L and {i}R overlap by 0.50 mm^2 where they stand after release"
              for i in range(16)]
    assert core.flag_summary(flags) == "16 steep wedges, 16 overlaps"
