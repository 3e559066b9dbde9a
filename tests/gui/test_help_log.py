"""Help ▸ help (F1) and About; the Messages dock keeps failures and the
traceback of anything unexpected, while the window shows one plain line."""

from __future__ import annotations

import logging
import re

import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QMessageBox

from studio.gui.help import HelpWindow, guide_path


def test_f1_opens_the_user_guide(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    assert guide_path() is not None and guide_path().name == "gui.md"
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=5000)
    qtbot.keyClick(w, Qt.Key.Key_F1)
    window = w.findChild(HelpWindow)
    assert window is not None and window.isVisible()
    text = window.browser.toPlainText()
    assert "The desktop studio" in text and "Messages" in text  # docs/gui.md, rendered
    assert "#" not in text.splitlines()[0]  # Markdown rendered, not shown raw
    window.close()


def test_about_names_the_version(make_window, monkeypatch):
    import studio

    shown = []
    monkeypatch.setattr(QMessageBox, "about",
                        staticmethod(lambda parent, title, text: shown.append((title, text))))
    w = make_window("hemisphere", solve=False)
    w.about_action.trigger()
    assert shown and shown[0][0] == "About Buckle Studio"
    assert studio.__version__ in shown[0][1] and "Qt" in shown[0][1]


def test_studio_warnings_reach_the_log_with_their_traceback(make_window):
    w = make_window("hemisphere", solve=False)
    try:
        raise ValueError("a broken preset file")
    except ValueError:
        logging.getLogger("studio.geometry.presets").exception("cannot read a preset")
    from PySide6.QtWidgets import QApplication

    QApplication.processEvents()
    entry = w.messages.find("geometry.presets")[-1]
    assert entry.level == "error" and entry.text == "cannot read a preset"
    assert any("ValueError: a broken preset file" in line for line in entry.details)
    assert any("Traceback" in line for line in entry.details)
    # and it is on screen in the dock, details as children
    tree = w.log_view.tree
    item = tree.topLevelItem(tree.topLevelItemCount() - 1)
    assert item.text(2) == "cannot read a preset" and item.childCount() == len(entry.details)


@pytest.mark.qt_no_exception_capture
def test_an_unexpected_exception_is_one_line_on_screen_and_a_traceback_in_the_log(
        make_window, qtbot, capsys):
    """An exception nobody caught in a Qt callback: the studio's excepthook."""
    w = make_window("hemisphere", solve=False)

    def broken_slot():
        raise RuntimeError("something nobody expected")

    QTimer.singleShot(0, broken_slot)  # raised inside Qt's event loop, like a real slot
    qtbot.waitUntil(lambda: bool(w.messages.find("unexpected")), timeout=5000)
    entry = w.messages.find("unexpected")[-1]
    assert entry.text == "RuntimeError: something nobody expected"
    assert any("broken_slot" in line for line in entry.details)  # the traceback is kept
    status = w.statusBar().currentMessage()
    assert status.startswith("unexpected error: RuntimeError: something nobody expected")
    assert "Traceback" not in status


def test_an_unexpected_failure_of_the_live_solve_keeps_its_traceback(make_window):
    """Not a design problem but a bug (here: a request without a document):
    the window shows it failed, the log keeps where it happened."""
    from PySide6.QtWidgets import QApplication

    from studio.gui.live import LiveRequest

    w = make_window("hemisphere", solve=False)
    w.live.submit(LiveRequest(document=None))
    QApplication.processEvents()  # the log entry is queued from the worker's call
    entry = w.messages.find("gui.live")[-1]
    assert entry.level == "error" and "failed unexpectedly" in entry.text
    assert any("Traceback" in line for line in entry.details)
    assert any("AttributeError" in line for line in entry.details)
    assert w.readout.failed and "design failed" in w.readout.status.text()


def test_the_guide_screenshots_fit_the_help_window(qtbot):
    """The 1920 px screenshots made the guide scroll sideways to be read."""
    window = HelpWindow()
    qtbot.addWidget(window)
    window.resize(820, 640)
    window.show()
    qtbot.waitExposed(window)
    qtbot.wait(50)
    browser = window.browser
    assert "<img" in browser.document().toHtml(), "the guide shows screenshots"
    assert browser.horizontalScrollBar().maximum() == 0
    assert browser.document().idealWidth() <= browser.viewport().width()
    room = browser.viewport().width()
    html = browser.document().toHtml()
    widths = [float(w) for w in re.findall(r'<img[^>]*width="([0-9.]+)"', html)]
    assert widths and max(widths) > 0.8 * room  # fitted to the window, not to a guess
    window.resize(1200, 800)  # wider: the images grow with it, never past natural size
    qtbot.wait(50)
    assert browser.horizontalScrollBar().maximum() == 0
