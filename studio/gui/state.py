"""The application state: one evented model the widgets watch.

It holds the current design document, the last good simulation of it, the
selected sample point and the path of the project file. Widgets never talk to
each other; they change the state (through undo commands for edits) and
redraw on its signals. The wiring is in one place,
``MainWindow._connect_state`` (napari's evented models + ``qt_viewer``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, Signal

from studio.workspace import surface_key


class AppState(QObject):
    """Evented holder of the design, its simulation and the selection.

    Signals carry the new value; a setter that gets an equal value (the
    identical object) emits nothing, so views can write back without loops.
    """

    documentChanged = Signal(object)  # DesignDocument
    surfaceChanged = Signal(object)  # the new document, only when its surface changed
    simulationChanged = Signal(object)  # Simulation or None
    solveFailed = Signal(str)  # why the latest live solve failed (last good shape stays)
    selectionChanged = Signal(int)  # index of the selected sample point, -1 none
    pathChanged = Signal(object)  # Path | None
    statusMessage = Signal(str, int)  # text, timeout ms (0: until replaced)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._document: Any = None
        self._simulation: Any = None
        self._simulated_document: Any = None
        self._selection = -1
        self._path: Path | None = None

    # -- document --------------------------------------------------------
    @property
    def document(self) -> Any:
        return self._document

    def set_document(self, document: Any) -> None:
        """Replace the design (called by undo commands and project loading)."""
        if document is self._document:
            return
        old = self._document
        self._document = document
        if old is None or surface_key(old) != surface_key(document):
            self.surfaceChanged.emit(document)
        self.documentChanged.emit(document)

    # -- simulation ------------------------------------------------------
    @property
    def simulation(self) -> Any:
        """The last successful simulation (of ``simulated_document``)."""
        return self._simulation

    @property
    def simulated_document(self) -> Any:
        return self._simulated_document

    def set_simulation(self, simulation: Any, document: Any = None) -> None:
        self._simulation = simulation
        self._simulated_document = document
        self.simulationChanged.emit(simulation)

    def report_solve_failure(self, message: str) -> None:
        self.solveFailed.emit(message)

    # -- selection and file ------------------------------------------------
    @property
    def selection(self) -> int:
        return self._selection

    def set_selection(self, index: int) -> None:
        if index != self._selection:
            self._selection = index
            self.selectionChanged.emit(index)

    @property
    def path(self) -> Path | None:
        return self._path

    def set_path(self, path: Path | None) -> None:
        self._path = None if path is None else Path(path)
        self.pathChanged.emit(self._path)

    def status(self, text: str, timeout_ms: int = 5000) -> None:
        self.statusMessage.emit(text, timeout_ms)
