"""The Messages dock: what the studio has to tell, kept (FreeCAD's Report view).

The status bar shows one line and forgets it; this log keeps solver failures,
export flags with the wedges they name, optimizer failures grouped by reason
and the traceback of anything unexpected. An entry is one line with optional
detail lines (the wedges of an export, the reasons of failed evaluations, a
traceback), shown as the entry's children.

Three ways in: :meth:`MessageLog.add` from the GUI thread, :meth:`MessageLog.post`
from any thread (queued to the GUI thread), and Python ``logging`` through
:class:`LogHandler` (warnings and errors of the ``studio`` loggers). An
excepthook installed by :func:`install_excepthook` sends a Python exception
nobody caught to the log with its traceback and a plain one-line message to
the window's status bar: the user never sees a traceback pop up.
"""

from __future__ import annotations

import logging
import sys
import time
import traceback
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field

import shiboken6
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QColor, QGuiApplication
from PySide6.QtWidgets import (
    QHBoxLayout,
    QPushButton,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

LEVELS = ("info", "warning", "error")
_COLOURS = {"info": "#202020", "warning": "#8a5a00", "error": "#b00000"}
MAX_ENTRIES = 2000  # a long session's log stays cheap to draw


@dataclass(frozen=True)
class LogEntry:
    """One message: when (s since the epoch), how bad, from where, what."""

    when: float
    level: str  # one of LEVELS
    source: str  # "solve", "export", "optimize", "unexpected", ...
    text: str
    details: tuple[str, ...] = field(default_factory=tuple)


class MessageLog(QObject):
    """The kept messages of one window; ``added`` fires on the GUI thread."""

    added = Signal(object)  # LogEntry
    _posted = Signal(object)  # LogEntry, from any thread

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.entries: list[LogEntry] = []
        # an AutoConnection: emitted from another thread it is queued to this
        # object's (the GUI) thread, so entries are only ever appended there
        self._posted.connect(self._append)

    def add(self, level: str, source: str, text: str, details=()) -> LogEntry:
        """Keep a message (GUI thread); ``details`` are lines shown under it."""
        entry = LogEntry(time.time(), level if level in LEVELS else "info", source, str(text),
                         tuple(str(d) for d in details))
        self._append(entry)
        return entry

    def post(self, level: str, source: str, text: str, details=()) -> None:
        """Keep a message from any thread (delivered on the GUI thread)."""
        if shiboken6.isValid(self):
            self._posted.emit(LogEntry(time.time(), level if level in LEVELS else "info",
                                       source, str(text), tuple(str(d) for d in details)))

    def _append(self, entry: LogEntry) -> None:
        self.entries.append(entry)
        del self.entries[:-MAX_ENTRIES]
        self.added.emit(entry)

    def find(self, source: str | None = None, level: str | None = None) -> list[LogEntry]:
        """The entries from ``source`` and/or of ``level`` (tests, copy)."""
        return [e for e in self.entries
                if (source is None or e.source == source) and (level is None or e.level == level)]


class LogView(QWidget):
    """The dock's widget: a tree of entries (detail lines as children)."""

    def __init__(self, log: MessageLog, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.log = log
        self.tree = QTreeWidget()
        self.tree.setObjectName("messageTree")
        self.tree.setColumnCount(3)
        self.tree.setHeaderLabels(["time", "from", "message"])
        self.tree.setUniformRowHeights(True)
        self.tree.setWordWrap(False)
        self.tree.setToolTip("Everything the studio reported this session: solver and export "
                             "problems, optimizer failures by reason, unexpected errors with "
                             "their traceback. Expand an entry for its details.")
        clear = QPushButton("Clear")
        clear.setToolTip("Forget the messages shown here")
        clear.clicked.connect(self.clear)
        copy = QPushButton("Copy")
        copy.setToolTip("Copy every message, with its details, to the clipboard")
        copy.clicked.connect(self.copy)
        buttons = QVBoxLayout()  # beside the list: the dock stays a few rows high
        buttons.addWidget(copy)
        buttons.addWidget(clear)
        buttons.addStretch(1)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.tree, 1)
        layout.addLayout(buttons)
        for entry in log.entries:
            self._show(entry)
        log.added.connect(self._show)

    def _show(self, entry: LogEntry) -> None:
        stamp = time.strftime("%H:%M:%S", time.localtime(entry.when))
        item = QTreeWidgetItem([stamp, entry.source, entry.text])
        item.setForeground(2, QColor(_COLOURS[entry.level]))
        item.setToolTip(2, entry.text)
        for line in entry.details:
            child = QTreeWidgetItem(["", "", line])
            child.setToolTip(2, line)
            item.addChild(child)
        self.tree.addTopLevelItem(item)
        while self.tree.topLevelItemCount() > MAX_ENTRIES:
            self.tree.takeTopLevelItem(0)
        self.tree.scrollToItem(item)
        self.tree.resizeColumnToContents(0)
        self.tree.resizeColumnToContents(1)

    def clear(self) -> None:
        self.log.entries.clear()
        self.tree.clear()

    def text(self) -> str:
        """Every entry with its details, as plain text."""
        lines = []
        for e in self.log.entries:
            stamp = time.strftime("%H:%M:%S", time.localtime(e.when))
            lines.append(f"{stamp} [{e.level}] {e.source}: {e.text}")
            lines += [f"    {d}" for d in e.details]
        return "\n".join(lines)

    def copy(self) -> None:
        QGuiApplication.clipboard().setText(self.text())


# ---------------------------------------------------------------------------
# Python logging and uncaught exceptions -> the log of the newest window
#
# One handler and one hook per process, each pointing (weakly) at the log of
# the window that installed it last: windows come and go (tests open dozens),
# and a hook per window would chain through dead ones.


class LogHandler(logging.Handler):
    """Feeds ``studio`` log records of WARNING and above into a MessageLog."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self._log: weakref.ref[MessageLog] | None = None

    def target(self, log: MessageLog) -> None:
        self._log = weakref.ref(log)

    def emit(self, record: logging.LogRecord) -> None:
        log = self._log() if self._log is not None else None
        if log is None:
            return
        try:
            text = record.getMessage()
        except Exception:  # noqa: BLE001 - a bad format string must not raise inside logging
            text = str(record.msg)
        details: list[str] = []
        if record.exc_info:
            details = "".join(traceback.format_exception(*record.exc_info)).rstrip().splitlines()
        level = "error" if record.levelno >= logging.ERROR else "warning"
        log.post(level, record.name.removeprefix("studio."), text, details)


_HANDLER = LogHandler()


class _ExceptHook:
    """``sys.excepthook``: traceback to the log, one plain line to ``notify``."""

    def __init__(self, previous) -> None:
        self.previous = previous
        self._log: weakref.ref[MessageLog] | None = None
        self._notify: Callable[[], Callable[[str], None] | None] = lambda: None

    def target(self, log: MessageLog, notify: Callable[[str], None]) -> None:
        self._log = weakref.ref(log)
        # weakly: the process-wide hook must not keep a closed window alive
        if hasattr(notify, "__self__"):
            self._notify = weakref.WeakMethod(notify)
        else:
            self._notify = lambda: notify

    def __call__(self, exc_type, exc, tb) -> None:
        log = self._log() if self._log is not None else None
        if log is not None and shiboken6.isValid(log):
            line = f"{exc_type.__name__}: {exc}" if str(exc) else exc_type.__name__
            details = "".join(traceback.format_exception(exc_type, exc, tb)).rstrip()
            log.add("error", "unexpected", line, details.splitlines())
            notify = self._notify()
            if notify is not None:
                try:
                    notify(f"unexpected error: {line} (details in Messages)")
                except RuntimeError:  # the window's C++ side went first
                    pass
        # still the previous hook too: stderr for a terminal user, and a test
        # harness that fails tests on exceptions in Qt callbacks keeps seeing them
        if self.previous is not None:
            self.previous(exc_type, exc, tb)


def install(log: MessageLog, notify: Callable[[str], None]) -> _ExceptHook:
    """Send ``studio`` warnings/errors and uncaught exceptions to ``log``.

    ``notify(text)`` shows the one-line message of an uncaught exception
    (the status bar). Returns the installed hook.
    """
    _HANDLER.target(log)
    root = logging.getLogger("studio")
    if _HANDLER not in root.handlers:
        root.addHandler(_HANDLER)
    hook = sys.excepthook
    if not isinstance(hook, _ExceptHook):
        hook = _ExceptHook(sys.excepthook)
        sys.excepthook = hook
    hook.target(log, notify)
    return hook


def level_colour(level: str) -> str:
    """The colour a level is written in (also used by the Errors readout)."""
    return _COLOURS.get(level, _COLOURS["info"])


__all__ = ["LEVELS", "LogEntry", "LogHandler", "LogView", "MessageLog", "install",
           "level_colour"]
