"""Screenshots of the window as the screen shows it (``--screenshot`` and
View > Save screenshot share this)."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtGui import QGuiApplication, QPixmap

SETTLE_MS = 150  # before a screenshot: the 3D pane's paint reaches the screen


def _settle(ms: int) -> None:
    """Run the event loop for ``ms``: queued paints happen and reach the screen."""
    loop = QEventLoop()
    QTimer.singleShot(ms, loop.quit)
    loop.exec()  # safe: Qt event loop


def screenshot(window, path: Path) -> bool:
    """Save a PNG of the window as the screen shows it.

    The pixels come from the windowing system (``QScreen.grabWindow``: on X,
    GetImage of the window), so the file shows what a person sees -- a 3D
    pane that never reached the screen would be black here too. Where the
    platform cannot read windows back (Wayland, offscreen) it falls back to
    ``QWidget.grab()``, Qt's own rendering of the widgets.
    """
    window.view3d.render()
    _settle(SETTLE_MS)
    pixmap = QPixmap()
    handle = window.windowHandle()
    screen = QGuiApplication.primaryScreen()
    if handle is not None and handle.isExposed() and screen is not None:
        pixmap = screen.grabWindow(window.winId())
    if pixmap.isNull() or pixmap.size() != window.size() * window.devicePixelRatio():
        pixmap = window.grab()
    path.parent.mkdir(parents=True, exist_ok=True)
    return bool(pixmap.save(str(path)))
