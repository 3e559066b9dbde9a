"""Exports are all or nothing: a full disk partway leaves no truncated file,
no staging folder and an earlier export untouched; bad output paths are refused."""

import errno
import json
import os

import numpy as np
import pytest
import synthetic as sy

import studio.design.fileio as fileio
from studio.cli import main
from studio.design.fileio import FileError, atomic_write
from studio.export import ExportOptions, export_all
from studio.export.dxf import Drawing, write_dxf

OPTS = ExportOptions(figure=False)


@pytest.fixture(scope="module")
def doc():
    return sy.star_design(n=4, alpha0=np.pi / 3)


class FullDisk:
    """The disk fills up during the ``at``-th file write: half of that file's
    bytes reach it, then ENOSPC (as write(2) does on a full disk)."""

    def __init__(self, monkeypatch, at: int):
        self.at, self.calls = at, 0
        self.real = fileio._write_all
        monkeypatch.setattr(fileio, "_write_all", self)

    def __call__(self, fd, data):
        self.calls += 1
        if self.calls == self.at:
            self.real(fd, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.real(fd, data)


def _tree(folder):
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def n_files(tmp_path_factory, doc):
    out = tmp_path_factory.mktemp("count")
    summary = export_all(doc, out, OPTS)
    return len(summary.files)


def test_a_complete_export_leaves_no_staging_or_temp_files(tmp_path, doc, n_files):
    summary = export_all(doc, tmp_path / "out", OPTS)
    names = sorted(p.name for p in (tmp_path / "out").rglob("*"))
    assert not [n for n in names if n.startswith(".")]
    assert len(summary.files) == n_files >= 6
    for path in summary.files.values():
        assert path.is_file() and path.stat().st_size > 0
        assert (tmp_path / "out") in path.parents
    assert json.loads((tmp_path / "out" / "report.json").read_text())["files"]["precursor"] == (
        "precursor.dxf")


@pytest.mark.parametrize("at", [1, 2, 3, 5, -1])
def test_full_disk_into_a_new_folder_leaves_nothing(tmp_path, monkeypatch, doc, n_files, at):
    disk = FullDisk(monkeypatch, at if at > 0 else n_files)
    with pytest.raises(OSError) as err:
        export_all(doc, tmp_path / "new" / "out", OPTS)
    assert err.value.errno == errno.ENOSPC
    assert disk.calls == (at if at > 0 else n_files)
    assert list(tmp_path.iterdir()) == []  # both folders it created are gone


@pytest.mark.parametrize("at", [2, 4, -1])
def test_full_disk_keeps_an_earlier_export_whole(tmp_path, monkeypatch, doc, n_files, at):
    out = tmp_path / "out"
    export_all(doc, out, OPTS)
    (out / "notes.txt").write_text("mine")
    before = _tree(out)
    other = sy.star_design(n=6, alpha0=np.pi / 4)  # different files, same names
    FullDisk(monkeypatch, at if at > 0 else n_files)
    with pytest.raises(OSError):
        export_all(other, out, OPTS)
    assert _tree(out) == before
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_cli_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch, capsys, doc):
    src = tmp_path / "d.json"
    src.write_text(json.dumps(doc))
    FullDisk(monkeypatch, 2)
    assert main(["export", str(src), "--out", str(tmp_path / "out"), "--no-figure"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert err.startswith(f"studio export: cannot write to {tmp_path / 'out'}")
    assert "No space left on device" in err and "nothing was written" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json"]


@pytest.mark.parametrize("out", ["", "   "])
def test_cli_refuses_an_empty_output_folder(tmp_path, monkeypatch, capsys, doc, out):
    src = tmp_path / "d.json"
    src.write_text(json.dumps(doc))
    monkeypatch.chdir(tmp_path)
    assert main(["export", str(src), "--out", out, "--no-figure"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "studio export: --out is empty: name the output folder (. for this one)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json"]


def test_export_all_refuses_an_empty_folder_too(doc):
    with pytest.raises(ValueError, match="output folder path is empty"):
        export_all(doc, "", OPTS)


def test_cli_output_folder_that_is_a_file(tmp_path, capsys, doc):
    src = tmp_path / "d.json"
    src.write_text(json.dumps(doc))
    assert main(["export", str(src), "--out", str(src), "--no-figure"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"studio export: cannot write to {src}")
    assert json.loads(src.read_text()) == doc


@pytest.mark.parametrize("kind", ["fifo", "device", "binary", "deep"])
def test_cli_hostile_input_documents(tmp_path, capsys, kind):
    src = tmp_path / "d.json"
    if kind == "fifo":
        os.mkfifo(src)
        expect = "is a FIFO"
    elif kind == "device":
        src.symlink_to("/dev/zero")
        expect = "is a device"
    elif kind == "binary":
        src.write_bytes(bytes(range(128, 256)))
        expect = "not UTF-8 text"
    else:
        src.write_text("[" * 50_000 + "]" * 50_000)
        expect = "nested 50000 levels deep"
    assert main(["export", str(src), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and expect in err
    assert not (tmp_path / "o").exists()


# -- the shared writer ---------------------------------------------------------------


def test_atomic_write_keeps_the_old_file_on_a_full_disk(tmp_path, monkeypatch):
    path = tmp_path / "a.txt"
    path.write_text("old content")
    FullDisk(monkeypatch, 1)
    with pytest.raises(OSError):
        atomic_write(path, "new content " * 1000)
    assert path.read_text() == "old content"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_atomic_write_fsyncs_before_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace",
                        lambda a, b: (events.append("replace"), real_replace(a, b))[1])
    atomic_write(tmp_path / "b.bin", b"\x00\x01")
    assert events[:2] == ["fsync", "replace"]
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"


def test_atomic_write_refuses_special_targets(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(FileError, match="is a FIFO"):
        atomic_write(fifo, "x")
    with pytest.raises(FileError, match="is a folder"):
        atomic_write(tmp_path, "x")
    with pytest.raises(FileError, match="path is empty"):
        atomic_write("", "x")
    with pytest.raises(FileError, match="is a device"):
        atomic_write("/dev/null", "x")


def test_write_dxf_is_atomic(tmp_path, monkeypatch):
    d = Drawing()
    d.add_loop("CUT", np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    path = write_dxf(d, tmp_path / "x.dxf")
    good = path.read_bytes()
    assert b"LWPOLYLINE" in good
    FullDisk(monkeypatch, 1)
    with pytest.raises(OSError):
        write_dxf(d, path, lines_arcs=True)
    assert path.read_bytes() == good


def test_a_folder_it_cannot_write_leaves_no_folders(tmp_path, monkeypatch, doc):
    """The staging folder cannot be made (a read-only parent, a full disk):
    the folders the export had just created are removed again."""
    import tempfile

    def refuse(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    with pytest.raises(OSError):
        export_all(doc, tmp_path / "a" / "b", OPTS)
    assert list(tmp_path.iterdir()) == []
