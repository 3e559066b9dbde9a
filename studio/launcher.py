"""Entry point of the ``studio`` command.

With no arguments, or ``studio gui ...``, it opens the desktop window; every
other subcommand is the headless CLI. The split lives here, outside both
``studio.cli`` and ``studio.gui``, so that the headless CLI never imports Qt.
"""

from __future__ import annotations

import importlib
import multiprocessing
import sys


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the GUI or the headless CLI; returns the exit status."""
    # in a frozen bundle a spawned GA/live-solve worker re-enters here: run it
    # as a worker, not as a second window (a no-op outside a bundle)
    multiprocessing.freeze_support()
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] == "gui":
        try:
            gui = importlib.import_module("studio.gui.app")
        except ImportError as exc:  # the [gui] extra is not installed
            print(f"studio: the GUI needs the [gui] extra: {exc}", file=sys.stderr)
            return 2
        return int(gui.main(args[1:]) or 0)
    cli = importlib.import_module("studio.cli")
    return int(cli.main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
