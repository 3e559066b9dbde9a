"""Small helpers of the GUI tests: real mouse drags and screenshots."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication, QMessageBox, QWidget

ARTIFACTS = Path(__file__).resolve().parents[2] / "artifacts" / "gui"


def _send(widget: QWidget, kind, pos: QPoint, button, buttons) -> None:
    local = QPointF(pos)
    event = QMouseEvent(kind, local, QPointF(widget.mapToGlobal(pos)), button, buttons,
                        Qt.KeyboardModifier.NoModifier)
    QApplication.sendEvent(widget, event)


def drag(widget: QWidget, start: QPoint, end: QPoint, steps: int = 10, on_step=None) -> None:
    """Press at ``start``, move in ``steps`` to ``end`` with the button held, release.

    Sent as real QMouseEvents to the widget (the view's viewport), the same
    path a user's mouse takes through QGraphicsView to the item.
    """
    left = Qt.MouseButton.LeftButton
    _send(widget, QMouseEvent.Type.MouseButtonPress, start, left, left)
    for i in range(1, steps + 1):
        t = i / steps
        p = QPoint(round(start.x() + t * (end.x() - start.x())),
                   round(start.y() + t * (end.y() - start.y())))
        _send(widget, QMouseEvent.Type.MouseMove, p, Qt.MouseButton.NoButton, left)
        if on_step is not None:
            on_step(i)
    _send(widget, QMouseEvent.Type.MouseButtonRelease, end, left, Qt.MouseButton.NoButton)


def double_click_preset(qtbot, panel, name: str) -> None:
    """Click, then double-click preset ``name``'s thumbnail in the gallery, as a user does."""
    gallery = panel.gallery
    item = panel.preset_item(name)
    gallery.doItemsLayout()
    gallery.scrollToItem(item)
    rect = gallery.visualItemRect(item)
    qtbot.mouseClick(gallery.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    qtbot.mouseDClick(gallery.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())


def save_shot(widget: QWidget, name: str) -> Path:
    """Save a PNG of ``widget`` under artifacts/gui/ (looked at by a human)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    widget.grab().save(str(path))
    return path


def record_critical(monkeypatch) -> list[str]:
    """Make QMessageBox.critical record its text instead of waiting for a click."""
    shown: list[str] = []
    monkeypatch.setattr(QMessageBox, "critical",
                        staticmethod(lambda parent, title, text, *a: shown.append(text)))
    return shown


def answer_questions(monkeypatch, button, asked: list[str]) -> None:
    """Make QMessageBox.question answer ``button``, recording each question's text."""

    def question(*args, **kwargs):
        asked.append(args[2])
        return button

    monkeypatch.setattr(QMessageBox, "question", staticmethod(question))
