"""File > Export: DXF, STL and report written by export_all in a worker."""

from __future__ import annotations

import json

from PySide6.QtWidgets import QFileDialog

from studio import workspace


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
        assert workspace.flag_summary(flags) in w.statusBar().currentMessage()
        assert all("wedge" in f or "prestrain" in f or "site" in f for f in flags)
        named = {wd["name"] for wd in report["wedges"]}
        assert any(name in " ".join(flags) for name in named)
    else:
        assert "no problems flagged" in w.statusBar().currentMessage()


def test_flag_summary_counts_each_kind():
    flags = [f"wedge {i}L: face at 41.0 deg exceeds the 35.0 deg limit" for i in range(16)]
    flags += [f"wedges {i}L and {i}R overlap by 0.50 mm^2 where they stand after release"
              for i in range(16)]
    assert workspace.flag_summary(flags) == "16 steep wedges, 16 overlaps"


def _printed_eq27(tmp_path):
    """A project on eq. 27 as printed (without its preset's plane): it never
    reaches the platform, so its design fails at once (a quick failure)."""
    from studio.design.document import DesignDocument
    from studio.design.sliced import SlicedDesign

    printed = {k: v for k, v in workspace.preset_spec("general-27").items() if k != "plane"}
    path = tmp_path / "eq27-printed.project.json"
    path.write_text(DesignDocument(design=SlicedDesign(surface=printed)).to_json())
    return str(path)


def test_a_failed_design_is_refused_before_the_folder_is_asked(make_window, tmp_path):
    """The folder dialog opened for a design that does not exist, and the export
    then failed with 'studio.design….DesignProblem: …' in a message box."""
    w = make_window("hemisphere")
    w.load_initial(_printed_eq27(tmp_path))  # no strategy designs it: shown as failed
    assert w.readout.failed and w.readout.failure_message.startswith("design failed")
    # conftest fails the test if a folder dialog opens
    w.export_action.trigger()
    entry = w.messages.find("export")[-1]
    assert entry.level == "error" and entry.text.startswith("cannot export: design failed:")
    assert "\n" not in entry.text and "studio." not in entry.text
    assert w.statusBar().currentMessage() == entry.text


def test_an_export_failure_is_one_plain_line_and_no_progress_window_stays(
        make_window, qtbot, tmp_path, monkeypatch):
    """The box said 'studio.design.errors.DesignError: … use the general caged
    strategy' (a class path, and a control the studio does not have); and no
    window-modal progress may stay up over it while it is open."""
    from PySide6.QtWidgets import QMessageBox, QProgressDialog

    w = make_window("hemisphere")
    w.load_initial(_printed_eq27(tmp_path))  # its design fails at once: a quick failure
    seen = {}

    def critical(parent, title, text, *args, **kwargs):
        qtbot.wait(700)  # the box's own event loop runs while it is open
        seen["text"] = text
        seen["progress"] = [d for d in w.findChildren(QProgressDialog) if d.isVisible()]
        return QMessageBox.StandardButton.Ok

    monkeypatch.setattr(QMessageBox, "critical", staticmethod(critical))
    with qtbot.waitSignal(w.exportFinished, timeout=60_000) as done:
        w.export_to(tmp_path / "out")
    assert not done.args[0].ok
    assert seen["progress"] == []
    assert seen["text"].startswith("Export failed:\n")
    assert "studio." not in seen["text"] and "use the general caged" not in seen["text"]
