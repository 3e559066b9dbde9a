"""Hostile project files and output paths: one line, exit 2, nothing hangs."""

import json
import os
import re
import subprocess
import sys
import time

import pytest

from studio.cli import main
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument, read_project
from studio.design.errors import DesignError
from studio.design.fileio import MAX_BYTES, MAX_DEPTH, json_depth
from studio.geometry.errors import StudioInputError

PROJECT = DesignDocument(design=CentralDesign(surface="hemisphere", elements=20)).to_json()


def _refusal(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "make, expect",
    [
        (lambda p: _write(p, b"[" * 100_000 + b"]" * 100_000), "nested 100000 levels deep"),
        (lambda p: _write(p, b'{"a":' * 200 + b"1" + b"}" * 200), "nested 200 levels deep"),
        (lambda p: _write(p, b"\xff\xfe" + PROJECT.encode("utf-16-le")), "UTF-16 (little-endian)"),
        (lambda p: _write(p, b"\xfe\xff" + PROJECT.encode("utf-16-be")), "UTF-16 (big-endian)"),
        (lambda p: _write(p, b"\xff\xfe\x00\x00" + PROJECT.encode("utf-32-le")), "UTF-32"),
        (lambda p: _write(p, bytes(range(128, 256)) * 3), "not UTF-8 text: byte 0x80"),
        (lambda p: _write(p, PROJECT.replace('"hemisphere"', '"h\u00e9mi"').encode("latin-1")),
         "not UTF-8 text: byte 0xe9 at line 4, column 16"),
        (lambda p: _write(p, b'{"format": NaN}'), "NaN is not a JSON number"),
        (lambda p: _write(p, b'{"format": -Infinity}'), "-Infinity is not a JSON number"),
        (lambda p: _write(p, b'{"v": ' + b"9" * 5000 + b"}"), "not valid JSON: Exceeds the limit"),
        (lambda p: _write(p, b'{"format": "buckle'), "not valid JSON: Unterminated string"),
        (lambda p: _write(p, b""), "not valid JSON: Expecting value (line 1, column 1)"),
        (lambda p: _write(p, b"[1, 2]"), "top level must be a JSON object"),
    ],
    ids=["deep-100000", "deep-objects", "utf16le", "utf16be", "utf32", "random-bytes",
         "latin1-name", "nan", "infinity", "huge-int", "truncated", "empty", "list"],
)
@pytest.mark.parametrize("command", ["design", "solve", "optimize"])
def test_bad_project_files_are_one_line(tmp_path, capsys, make, expect, command):
    path = make(tmp_path / "bad.json")
    line = _refusal(capsys, [command, str(path)])
    assert line.startswith(f"studio {command}: project file {path}")
    assert expect in line


def test_utf8_bom_is_accepted(tmp_path, capsys):
    path = _write(tmp_path / "bom.json", b"\xef\xbb\xbf" + PROJECT.encode())
    assert read_project(path).design.elements == 20
    assert main(["design", str(path)]) == 0


def test_the_depth_limit_is_exact_and_strings_do_not_count(tmp_path):
    assert json_depth('{"a": "[[[[{{{{", "b": [[1]]}') == 3
    assert json_depth(r'["\"[[[", [[]]]') == 3
    ok = _write(tmp_path / "ok.json", b"[" * MAX_DEPTH + b"]" * MAX_DEPTH)
    with pytest.raises(DesignError, match="top level must be a JSON object"):
        read_project(ok)  # parsed (depth allowed), then refused as a project
    deep = _write(tmp_path / "deep.json", b"[" * (MAX_DEPTH + 1) + b"]" * (MAX_DEPTH + 1))
    with pytest.raises(DesignError, match=f"nested {MAX_DEPTH + 1} levels deep"):
        read_project(deep)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "dev-null", "folder"])
def test_special_files_are_refused_at_once(tmp_path, capsys, kind):
    path = tmp_path / "p.json"
    if kind == "fifo":
        os.mkfifo(path)
        expect = "is a FIFO (named pipe), not a regular file"
    elif kind == "folder":
        path.mkdir()
        expect = "is a folder, not a regular file"
    else:
        path.symlink_to("/dev/zero" if kind == "dev-zero" else "/dev/null")
        expect = "is a device, not a regular file"
    t0 = time.perf_counter()
    line = _refusal(capsys, ["design", str(path)])
    assert time.perf_counter() - t0 < 5.0
    assert expect in line
    with pytest.raises(StudioInputError, match=re.escape(expect)):
        read_project(path)


def test_a_fifo_without_json_suffix_is_read_as_a_file_not_a_preset(tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.mkfifo("hemi")
    line = _refusal(capsys, ["design", "hemi"])
    assert "is a FIFO" in line


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path, capsys):
    path = tmp_path / "big.json"
    with open(path, "wb") as fh:
        fh.truncate(MAX_BYTES + 1)  # sparse: no disk used
    line = _refusal(capsys, ["design", str(path)])
    assert "larger than the 16 MiB limit" in line


def test_missing_and_unreadable_files(tmp_path, capsys):
    line = _refusal(capsys, ["design", str(tmp_path / "none.json")])
    assert f"cannot read {tmp_path}" in line and "No such file" in line
    if os.geteuid() != 0:
        locked = _write(tmp_path / "locked.json", PROJECT.encode())
        locked.chmod(0)
        assert "Permission denied" in _refusal(capsys, ["design", str(locked)])


def test_surface_errors_of_a_project_are_one_line(tmp_path, capsys):
    """A SurfaceError raised while the design is built (not only DesignError)."""
    data = json.loads(PROJECT)
    data["surface"] = {"kind": "implicit", "F": "x - 1", "side": "x > 0", "scale": 25}
    path = tmp_path / "plane.json"
    path.write_text(json.dumps(data))
    for command in ("design", "solve"):
        line = _refusal(capsys, [command, str(path)])
        assert line.startswith(f"studio {command}: ")


def test_the_gui_reader_is_the_same_function(tmp_path):
    path = _write(tmp_path / "p.json", PROJECT.encode())
    assert read_project(path).to_json() == PROJECT
    assert DesignDocument.from_json(PROJECT.encode()).to_json() == PROJECT
    with pytest.raises(DesignError, match="UTF-16"):
        DesignDocument.from_json(b"\xff\xfe{}")


# -- output paths ---------------------------------------------------------------


def test_json_to_an_empty_path_is_refused(capsys):
    line = _refusal(capsys, ["design", "hemisphere", "--elements", "20", "--json", ""])
    assert "path is empty" in line


def test_json_to_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    line = _refusal(capsys, ["design", "hemisphere", "--elements", "20", "--json", str(fifo)])
    assert "is a FIFO" in line and "use - for stdout" in line
    assert fifo.is_fifo()  # left as it was


def test_json_is_written_atomically_and_through_a_symlink(tmp_path, capsys):
    real = tmp_path / "real.json"
    real.write_text("old")
    real.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert main(["design", "hemisphere", "--elements", "20", "--json", str(link)]) == 0
    assert link.is_symlink()
    assert json.loads(real.read_text())["format"] == "buckle-studio-design"
    assert real.stat().st_mode & 0o777 == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


def test_json_into_a_missing_folder(tmp_path, capsys):
    out = tmp_path / "nope" / "d.json"
    line = _refusal(capsys, ["design", "hemisphere", "--elements", "20", "--json", str(out)])
    assert "No such file or directory" in line


# -- bugs ------------------------------------------------------------------------


def _crashing_cli(tmp_path, *extra):
    """A real `studio` process whose design command hits a bug (a non-input error)."""
    code = (
        "import sys, studio.cli.design_cmd as d\n"
        "def boom(args):\n"
        "    return {}['missing']\n"
        "d.run = boom\n"
        "from studio.cli import main\n"
        f"sys.exit(main({[*extra, 'design', 'hemisphere']!r}))\n"
    )
    env = dict(os.environ, TMPDIR=str(tmp_path))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120)


def test_an_internal_error_is_one_line_with_the_traceback_in_a_file(tmp_path):
    res = _crashing_cli(tmp_path)
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert lines[0].startswith("studio design: internal error")
    assert "KeyError: 'missing'" in lines[0]
    crash = lines[0].split("traceback written to ")[1].strip()
    assert crash.startswith(str(tmp_path))
    text = open(crash).read()
    assert "Traceback (most recent call last)" in text and "boom" in text


def test_debug_prints_the_traceback(tmp_path):
    res = _crashing_cli(tmp_path, "--debug")
    assert res.returncode == 1
    assert "Traceback (most recent call last)" in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("studio design: internal error")
    assert not list(tmp_path.glob("studio-crash-*"))


# -- command-line syntax ------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["design", "hemisphere", "--elements", "abc"],
         "studio design: argument --elements: invalid int value: 'abc' "
         "(see studio design --help)"),
        (["nope"], "studio: argument COMMAND: invalid choice: 'nope'"),
        (["design"], "studio design: the following arguments are required: PRESET_OR_PROJECT"),
        (["bench", "solve", "--repeat", "x"], "studio bench solve: argument --repeat"),
        (["export", "d.json"], "studio export: the following arguments are required: --out"),
    ],
)
def test_argument_errors_are_one_line(capsys, argv, expect):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(expect), err
