"""Reading and writing files the user names, safely.

Reading: only regular files (a FIFO or ``/dev/zero`` behind a path would block
or never end), at most a stated size, decoded strictly as UTF-8 (a UTF-8
byte-order mark is accepted, UTF-16/32 refused by name) and, for JSON, nested
at most :data:`MAX_DEPTH` levels (the C parser recurses).

Writing: :func:`atomic_write` is the one way the core writes a file: a
temporary file in the target's folder, flushed and fsynced, then renamed over
the target, so a full disk or a crash never leaves a truncated file behind.

Every refusal is a :class:`FileError` whose message is one line naming the file.
"""

from __future__ import annotations

import errno
import json
import os
import re
import secrets
import stat
from pathlib import Path
from typing import Any

import numpy as np

from studio.geometry.errors import StudioInputError

#: largest project or document file read (bytes): a real project is a few kB,
#: the largest solve document of 8 ribbons x 2000 elements about 10 MB
MAX_BYTES = 16 * 1024 * 1024
#: deepest nesting of JSON arrays and objects accepted (real documents: < 10)
MAX_DEPTH = 64

_BOMS = (
    (b"\x00\x00\xfe\xff", "UTF-32 (big-endian)"),
    (b"\xff\xfe\x00\x00", "UTF-32 (little-endian)"),
    (b"\xfe\xff", "UTF-16 (big-endian)"),
    (b"\xff\xfe", "UTF-16 (little-endian)"),
)
_UTF8_BOM = b"\xef\xbb\xbf"
_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


class FileError(StudioInputError, ValueError):
    """A file that cannot be read or written as asked; the message names it."""


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_bytes(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_BYTES) -> bytes:
    """The bytes of the regular file at ``path`` (at most ``max_bytes``).

    FileError when it is missing, unreadable, not a regular file or too large.
    """
    name = os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO for reading must not wait for a writer
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise FileError(f"cannot read {name}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileError(f"{what} {name} is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise FileError(
                f"{what} {name} is {st.st_size / 2**20:.1f} MiB, larger than the "
                f"{max_bytes / 2**20:.0f} MiB limit"
            )
        chunks, total = [], 0
        while True:  # the file may grow while we read: never read past the limit
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise FileError(f"{what} {name} is larger than the "
                                f"{max_bytes / 2**20:.0f} MiB limit")
        return b"".join(chunks)
    except OSError as exc:
        raise FileError(f"cannot read {name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def decode_text(data: bytes, what: str = "file") -> str:
    """``data`` decoded strictly as UTF-8 (a leading UTF-8 byte-order mark dropped).

    FileError naming the first bad byte, or the encoding a UTF-16/32 mark shows.
    """
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            raise FileError(f"{what} is {encoding} text (byte-order mark {bom.hex(' ')}); "
                            "save it as UTF-8")
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM):]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FileError(
            f"{what} is not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line}, "
            f"column {col}; save it as UTF-8"
        ) from None


def json_depth(text: str | bytes) -> int:
    """The deepest nesting of arrays and objects in JSON text (strings skipped)."""
    raw = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    # a C-speed pass: drop strings, keep only brackets, then a running sum
    brackets = _STRING.sub(b"", raw).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    b = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((b == ord("[")) | (b == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


def _refuse_constant(token: str):
    raise ValueError(f"{token} is not a JSON number")


def parse_json(text: str, what: str = "file", max_depth: int = MAX_DEPTH,
               allow_nan: bool = False) -> Any:
    """Parse JSON text; FileError (one line, with line and column) if it is not
    JSON, nests deeper than ``max_depth`` or (unless ``allow_nan``) holds
    NaN/Infinity, which strict JSON does not have."""
    depth = json_depth(text)
    if depth > max_depth:
        raise FileError(f"{what} is nested {depth} levels deep, deeper than the "
                        f"{max_depth} allowed")
    try:
        if allow_nan:
            return json.loads(text)
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        # json's messages may end in "at" ("Unterminated string starting at")
        raise FileError(f"{what} is not valid JSON: {exc.msg} (line {exc.lineno}, "
                        f"column {exc.colno})") from None
    except RecursionError:
        raise FileError(f"{what} is nested deeper than the {max_depth} levels allowed") from None
    except ValueError as exc:  # NaN/Infinity, or an integer of more than 4300 digits
        # Python's own advice after the ";" (set_int_max_str_digits) is not the user's
        reason = str(exc).splitlines()[0].split(";")[0]
        raise FileError(f"{what} is not valid JSON: {reason}") from None


def read_json(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_BYTES,
              max_depth: int = MAX_DEPTH, allow_nan: bool = False) -> Any:
    """The JSON data of the regular UTF-8 file at ``path`` (see the module notes)."""
    label = f"{what} {os.fspath(path)}"
    data = read_bytes(path, what, max_bytes)
    return parse_json(decode_text(data, label), label, max_depth, allow_nan)


def _write_all(fd: int, data: bytes) -> None:
    """Write every byte of ``data`` to ``fd`` (os.write may write fewer)."""
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def check_output_path(path: str | os.PathLike, what: str = "output") -> Path:
    """``path`` as a Path fit to be written; FileError for an empty path or an
    existing target that is not a regular file (a FIFO, a device, a folder)."""
    name = os.fspath(path)
    if not name.strip():
        raise FileError(f"the {what} path is empty")
    try:
        st = os.stat(name)
    except FileNotFoundError:
        return Path(name)
    except OSError as exc:
        raise FileError(f"cannot write {what} {name}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise FileError(f"cannot write {what} {name}: it is {_kind(st.st_mode)}, not a "
                        "regular file")
    return Path(name)


def atomic_write(path: str | os.PathLike, data: bytes | str, what: str = "output") -> Path:
    """Write ``data`` (str: as UTF-8) to ``path`` all or nothing; returns the path.

    A temporary file in the same folder is written, flushed, fsynced and renamed
    over the target, so readers see the old file or the whole new one, never a
    part. A symlink is followed (the link stays, its target is replaced). An
    OSError (a full disk) propagates with nothing left behind.
    """
    target = check_output_path(path, what)
    if target.is_symlink():
        target = Path(os.path.realpath(target))
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    folder = target.parent
    tmp = folder / f".{target.name}.{secrets.token_hex(4)}.tmp"
    # 0o666 through the umask, as a plain open() would create the file
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        try:
            _write_all(fd, payload)
            os.fsync(fd)
        finally:
            os.close(fd)
        if target.exists():
            os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(folder)
    return target


def fsync_dir(folder: str | os.PathLike) -> None:
    """Make a rename in ``folder`` durable (best effort: not every system can)."""
    try:
        fd = os.open(os.fspath(folder) or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.EBADF, errno.EACCES):
            raise
    finally:
        os.close(fd)
