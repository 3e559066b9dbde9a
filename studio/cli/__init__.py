"""The headless ``studio`` command line: design, solve, optimize, export, bench.

Each subcommand lives in its own module with two functions,
``add_parser(subparsers)`` and ``run(args) -> int``. Output meant for scripts is
JSON; progress and messages go to stderr. Bad input exits non-zero with one
clear line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from studio import __version__
from studio.design.fileio import FileError, atomic_write, check_output_path
from studio.geometry.errors import StudioInputError

#: subcommand name -> module under studio.cli
COMMANDS = {
    "design": "studio.cli.design_cmd",
    "solve": "studio.cli.solve_cmd",
    "optimize": "studio.cli.optimize_cmd",
    "export": "studio.cli.export_cmd",
    "bench": "studio.cli.bench_cmd",
    "presets": "studio.cli.presets_cmd",
    "compare": "studio.cli.compare_cmd",
}


class UserError(StudioInputError):
    """A problem with the user's input: printed as one line, exit status 2."""


def write_stdout(text: str) -> int:
    """Write to stdout; a reader that leaves early (head, a pager) is not an error."""
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def write_json(target: str, data, command: str, indent: int | None = None) -> None:
    """Write ``data`` as strict JSON (no NaN) to the path ``target``, or stdout for "-".

    The file is written atomically (all or nothing); an empty path, a FIFO or a
    device as the target is refused (stdout is "-").
    """
    text = json.dumps(data, allow_nan=False, indent=indent) + "\n"
    if target == "-":
        write_stdout(text)
        return
    try:
        atomic_write(target, text, "--json output")
    except FileError as exc:
        raise UserError(f"{exc} (use - for stdout)") from None
    except OSError as exc:
        raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None
    print(f"studio {command}: wrote {target}", file=sys.stderr)


def check_output(target: str | None, option: str) -> None:
    """Refuse, before any long work, an output path that write_json or a
    checkpoint could not write: empty, a FIFO/device/folder, or in a missing folder."""
    if target is None or target == "-":
        return
    try:
        path = check_output_path(target, f"{option} output")
    except FileError as exc:
        raise UserError(str(exc)) from None
    folder = path.parent
    if option != "--checkpoint" and not folder.is_dir():  # checkpoints create theirs
        raise UserError(f"cannot write {option} output {target}: no folder {folder}")


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a refusal never spans lines)."""
    text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())
    return text or type(exc).__name__


def _os_message(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else ""
    what = exc.strerror or one_line(exc)
    return f"{where}: {what}" if where else what


def _internal_error(command: str, debug: bool) -> None:
    """Report a bug: the traceback goes to a file (or stderr with --debug)."""
    text = traceback.format_exc()
    exc = sys.exc_info()[1]
    summary = f"{type(exc).__name__}: {one_line(exc)}" if exc is not None else "unknown"
    if debug:
        sys.stderr.write(text)
        print(f"studio {command}: internal error ({summary})", file=sys.stderr)
        return
    stamp = time.strftime("%Y%m%d-%H%M%S")
    crash = Path(tempfile.gettempdir()) / f"studio-crash-{stamp}-{os.getpid()}.txt"
    try:
        atomic_write(crash, f"studio {__version__} {command}\n{text}", "traceback")
        where = f"traceback written to {crash}"
    except (OSError, FileError) as write_exc:
        where = f"could not write the traceback ({one_line(write_exc)}); run with --debug"
    print(f"studio {command}: internal error, please report it ({summary}); {where}",
          file=sys.stderr)


def _available() -> dict[str, object]:
    mods = {}
    for name, modname in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
    return mods


class _Parser(argparse.ArgumentParser):
    """argparse with its refusals on one line (its usage block is --help's job)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = _Parser(
        prog="studio",
        description="Buckle Studio, headless. Run 'studio' alone (or 'studio gui') for the window.",
    )
    parser.add_argument("--version", action="version", version=f"studio {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of an internal error instead of a file path")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    sub.add_parser("gui", help="open the desktop studio (needs the [gui] extra)")
    for mod in _available().values():
        mod.add_parser(sub)
    for sp in sub.choices.values():
        # also after the subcommand; SUPPRESS keeps "studio --debug CMD" working
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="print the traceback of an internal error")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand; returns the exit status.

    2 with one line for any refusal of input (the core's StudioInputError
    family, a file that cannot be read or written); 1 with one line and the
    traceback in a file for a bug (``--debug`` prints it instead).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    mod = _available()[args.command]
    try:
        return int(mod.run(args) or 0)
    except StudioInputError as exc:
        print(f"studio {args.command}: {one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file-level problem not caught nearer its cause
        print(f"studio {args.command}: {_os_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"studio {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception:  # noqa: BLE001 - a bug: one line, never a bare traceback
        _internal_error(args.command, getattr(args, "debug", False))
        return 1


if __name__ == "__main__":
    sys.exit(main())
