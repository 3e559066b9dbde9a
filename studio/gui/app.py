"""``studio gui``: open the window, optionally save a screenshot and exit.

    studio                                # hemisphere preset, default design, assembled
    studio gui paraboloid                 # another preset
    studio gui design.json                # a project file
    studio gui hemisphere --screenshot out.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from PySide6.QtCore import QCoreApplication, QEventLoop, QTimer
from PySide6.QtGui import QGuiApplication, QIcon
from PySide6.QtWidgets import QApplication, QMessageBox

from studio import __version__
from studio.gui.capture import screenshot
from studio.gui.resources import resource_path

SCREENSHOT_TIMEOUT_MS = 120_000
DEFAULT_TARGET = "hemisphere"  # studio.workspace.DEFAULT_PRESET, without importing the core


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"not a positive number of seconds: {text!r}")
    return value


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="studio gui", description="Buckle Studio desktop window")
    p.add_argument("target", nargs="?", metavar="PRESET_OR_PROJECT",
                   help="a preset name (default: hemisphere) or a project .json file")
    p.add_argument("--screenshot", metavar="PATH", type=Path,
                   help="wait until the design is assembled and drawn, save a PNG of "
                        "the whole window and exit")
    # a bundle's first launch compiles the solver's kernels first: minutes on
    # a loaded machine, where the default would give up on a working window
    p.add_argument("--timeout", metavar="SECONDS", type=_positive_seconds,
                   default=SCREENSHOT_TIMEOUT_MS / 1000,
                   help="with --screenshot: how long to wait for the assembled design "
                        f"(default {SCREENSHOT_TIMEOUT_MS // 1000} s)")
    return p.parse_args(argv)


def application(argv: list[str] | None = None) -> QApplication:
    """The QApplication (created once) with the names QSettings/QStandardPaths use."""
    QCoreApplication.setOrganizationName("BuckleStudio")
    QCoreApplication.setApplicationName("Buckle Studio")
    QCoreApplication.setApplicationVersion(__version__)
    app = QApplication.instance()
    if app is None:
        app = QApplication([sys.argv[0], *(argv or [])])
    if app.windowIcon().isNull():
        # the window's and the taskbar's icon; the desktop file name ties the
        # window to packaging/buckle-studio.desktop (Wayland's app id)
        QGuiApplication.setDesktopFileName("buckle-studio")
        app.setWindowIcon(QIcon(str(resource_path("icons", "studio.svg"))))
    return app


def wait_until_drawn(window, timeout_ms: int = SCREENSHOT_TIMEOUT_MS) -> bool:
    """Spin the event loop until the first live result is drawn (or timeout)."""
    if window._last_result is not None:
        return True
    loop = QEventLoop()
    timer = QTimer()
    timer.setSingleShot(True)
    timer.timeout.connect(loop.quit)
    window.liveApplied.connect(loop.quit)
    window.state.solveFailed.connect(loop.quit)
    timer.start(timeout_ms)
    loop.exec()  # safe: Qt event loop
    ok = timer.isActive()
    timer.stop()
    window.liveApplied.disconnect(loop.quit)
    window.state.solveFailed.disconnect(loop.quit)
    return ok


def open_target(target: str | None) -> tuple[Any, str]:
    """(document, "") for what the command line names, or (None, the problem in one line).

    Read here, before any window exists, with the core's own reader (regular
    files only, bounded size and depth, strict UTF-8): a bad file must never
    reach a modal dialog in screenshot mode, where nobody would close it.
    """
    from studio.design.document import load_source
    from studio.geometry.errors import StudioInputError

    source = target or DEFAULT_TARGET
    try:
        return load_source(source), ""
    except StudioInputError as exc:
        problem = str(exc)
    except (OSError, ValueError, RecursionError, MemoryError) as exc:
        problem = f"cannot open {source}: {type(exc).__name__}: {exc}"
    return None, " ".join(problem.split())  # one line, whatever the message held


def show_problem(window, target: str, problem: str) -> None:
    """The window could not open ``target``: the default design behind one message.

    The message comes once the event loop runs, over a window that already
    shows a surface, never an empty one.
    """
    from studio.gui.main_window import APP_NAME

    window.load_initial(None)
    window.state.status(f"cannot open {target}: {problem}", 0)
    window.messages.add("error", "file", f"cannot open {target}", [problem])
    QTimer.singleShot(0, window, lambda: QMessageBox.warning(
        window, APP_NAME, f"Cannot open {target}:\n{problem}\n\n"
        f"The {DEFAULT_TARGET} is open instead."))


def main(argv: list[str] | None = None) -> int:
    """Run the studio; returns the exit status (2: the target cannot be opened)."""
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    shooting = args.screenshot is not None
    doc, problem = open_target(args.target)
    if problem and shooting:
        print(f"studio: {problem}", file=sys.stderr)
        return 2
    from studio.gui import live

    if problem:  # the window opens the default design behind the message
        doc, _ = open_target(None)
    # the live-solve child starts now and assembles the design while the GUI
    # imports Qt and VTK: the first shape is ready soon after the window
    live.prestart(doc)
    app = application()
    from studio.gui.main_window import MainWindow  # after QApplication exists

    window = MainWindow(offer_recovery=not shooting)
    window.show()
    if problem:
        show_problem(window, args.target, problem)
    else:
        window.load_initial(args.target)
    if shooting:
        drawn = wait_until_drawn(window, round(args.timeout * 1000))
        ok = screenshot(window, args.screenshot)
        result = window._last_result
        window.undo_stack.setClean()  # nothing to save in screenshot mode
        window.close()
        window.deleteLater()
        QApplication.processEvents()
        live.discard_prestarted()
        if not drawn:
            print("studio: the design was not assembled in time "
                  f"({args.timeout:g} s)", file=sys.stderr)
            return 1
        if result is not None and result.solve_error:
            print(f"studio: the design was not assembled: {result.solve_error}",
                  file=sys.stderr)
        if not ok:
            print(f"studio: cannot write the screenshot {args.screenshot}", file=sys.stderr)
        return 0 if ok else 1
    status = int(app.exec())  # safe: Qt event loop
    live.discard_prestarted()
    return status


if __name__ == "__main__":
    sys.exit(main())
