"""The headless ``studio`` command line: design, solve, optimize, export, bench.

Each subcommand lives in its own module with two functions,
``add_parser(subparsers)`` and ``run(args) -> int``. Output meant for scripts is
JSON; progress and messages go to stderr. Bad input exits non-zero with one
clear line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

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
