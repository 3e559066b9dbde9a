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
from pathlib import Path

from studio import __version__

#: subcommand name -> module under studio.cli
COMMANDS = {
    "design": "studio.cli.design_cmd",
    "solve": "studio.cli.solve_cmd",
    "optimize": "studio.cli.optimize_cmd",
    "export": "studio.cli.export_cmd",
    "bench": "studio.cli.bench_cmd",
    "presets": "studio.cli.presets_cmd",
}


class UserError(Exception):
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
    """Write ``data`` as strict JSON (no NaN) to the path ``target``, or stdout for "-"."""
    text = json.dumps(data, allow_nan=False, indent=indent) + "\n"
    if target == "-":
        write_stdout(text)
        return
    try:
        Path(target).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None
    print(f"studio {command}: wrote {target}", file=sys.stderr)


def _available() -> dict[str, object]:
    mods = {}
    for name, modname in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
    return mods


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="studio",
        description="Buckle Studio, headless. Run 'studio' alone (or 'studio gui') for the window.",
    )
    parser.add_argument("--version", action="version", version=f"studio {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    sub.add_parser("gui", help="open the desktop studio (needs the [gui] extra)")
    for mod in _available().values():
        mod.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    mod = _available()[args.command]
    try:
        return int(mod.run(args) or 0)
    except UserError as exc:
        print(f"studio {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"studio {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
