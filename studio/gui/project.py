"""Project files on disk: recent files, autosave and crash recovery.

The project file is the design document's JSON (``DesignDocument.to_json``);
reading goes through ``from_json``, which raises on malformed or newer files
before anything in the window changes. Autosave writes the current document
to a recovery file in the user's data directory; a clean exit removes it, so
a recovery file found at start-up means the last session did not end well.
"""

from __future__ import annotations

import json
from pathlib import Path

from PySide6.QtCore import QObject, QSettings, QStandardPaths, QTimer, Signal

from studio.design.fileio import atomic_write as _atomic_write

MAX_RECENT = 8
AUTOSAVE_MS = 60_000


def data_dir() -> Path:
    """The user's data directory for the studio (created)."""
    path = Path(QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation))
    path.mkdir(parents=True, exist_ok=True)
    return path


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` so that a crash leaves either the old or the new file
    (the core's one fsyncing writer, studio.design.fileio.atomic_write)."""
    _atomic_write(Path(path), text, "project file")


class RecentFiles:
    """Most recently used project paths, kept in QSettings."""

    KEY = "recentFiles"

    def __init__(self, settings: QSettings) -> None:
        self._settings = settings

    def paths(self) -> list[Path]:
        raw = self._settings.value(self.KEY, [])
        if isinstance(raw, str):  # QSettings returns a lone string for 1-element lists
            raw = [raw]
        return [Path(p) for p in (raw or [])]

    def add(self, path: Path) -> None:
        path = Path(path).resolve()
        items = [p for p in self.paths() if p != path]
        items.insert(0, path)
        self._settings.setValue(self.KEY, [str(p) for p in items[:MAX_RECENT]])

    def remove(self, path: Path) -> None:
        items = [p for p in self.paths() if p != Path(path).resolve()]
        self._settings.setValue(self.KEY, [str(p) for p in items])


class Autosave(QObject):
    """Write the document to the recovery file every ``interval_ms`` while dirty."""

    saved = Signal(object)  # Path

    def __init__(self, recovery_path: Path, interval_ms: int = AUTOSAVE_MS,
                 parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.path = Path(recovery_path)
        self._source = None  # callable -> (json text, origin path or None) or None
        self.timer = QTimer(self, objectName="autosave")
        self.timer.setInterval(interval_ms)
        self.timer.timeout.connect(self.save_now)

    def start(self, source) -> None:
        """``source()`` returns the text to save, or None when nothing is unsaved."""
        self._source = source
        self.timer.start()

    def stop(self) -> None:
        self.timer.stop()

    def save_now(self) -> None:
        if self._source is None:
            return
        payload = self._source()
        if payload is None:
            return
        text, origin = payload
        wrapper = {"origin": None if origin is None else str(origin), "document": text}
        atomic_write(self.path, json.dumps(wrapper))
        self.saved.emit(self.path)

    def discard(self) -> None:
        """Remove the recovery file (clean exit, or the user declined recovery)."""
        self.path.unlink(missing_ok=True)

    def pending(self) -> tuple[str, Path | None] | None:
        """The text and origin path of a recovery file left by a crash, if any."""
        if not self.path.exists():
            return None
        try:
            wrapper = json.loads(self.path.read_text(encoding="utf-8"))
            origin = wrapper.get("origin")
            return str(wrapper["document"]), (Path(origin) if origin else None)
        except (OSError, ValueError, KeyError, TypeError):
            return None
