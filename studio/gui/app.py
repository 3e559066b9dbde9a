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

from PySide6.QtCore import QCoreApplication, QEventLoop, QTimer
from PySide6.QtWidgets import QApplication

from studio import __version__

SCREENSHOT_TIMEOUT_MS = 120_000


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="studio gui", description="Buckle Studio desktop window")
    p.add_argument("target", nargs="?", metavar="PRESET_OR_PROJECT",
                   help="a preset name (default: hemisphere) or a project .json file")
    p.add_argument("--screenshot", metavar="PATH", type=Path,
                   help="wait until the design is assembled and drawn, save a PNG of "
                        "the whole window and exit")
    return p.parse_args(argv)


def application(argv: list[str] | None = None) -> QApplication:
    """The QApplication (created once) with the names QSettings/QStandardPaths use."""
    QCoreApplication.setOrganizationName("BuckleStudio")
    QCoreApplication.setApplicationName("Buckle Studio")
    QCoreApplication.setApplicationVersion(__version__)
    app = QApplication.instance()
    if app is None:
        app = QApplication([sys.argv[0], *(argv or [])])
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


def screenshot(window, path: Path) -> bool:
    """Grab the whole window (3D view included) into a PNG."""
    window.view3d.plotter.render()
    QApplication.processEvents()
    path.parent.mkdir(parents=True, exist_ok=True)
    return bool(window.grab().save(str(path)))


def main(argv: list[str] | None = None) -> int:
    """Run the studio; returns the exit status."""
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    app = application()
    from studio.gui.main_window import MainWindow  # after QApplication exists

    shooting = args.screenshot is not None
    window = MainWindow(offer_recovery=not shooting)
    window.show()
    window.load_initial(args.target)
    if shooting:
        drawn = wait_until_drawn(window)
        ok = screenshot(window, args.screenshot)
        window.undo_stack.setClean()  # nothing to save in screenshot mode
        window.close()
        window.deleteLater()
        QApplication.processEvents()
        if not drawn:
            print("studio: the design was not assembled in time", file=sys.stderr)
        return 0 if ok else 1
    return int(app.exec())  # safe: Qt event loop


if __name__ == "__main__":
    sys.exit(main())
