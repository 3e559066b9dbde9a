"""File ▸ Compare with scan: a scan of the built part against the design shown.

The comparison (studio.assembly.compare, docs/compare.md) runs in a worker
thread: the shown design is solved, the scan read, aligned and measured. The
aligned scan is then drawn in the 3D view as points coloured by their
distance to the assembled design or to the target surface (mm); the figures
go to the dialog. Closing the dialog removes the points.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from PySide6.QtCore import QEvent, QObject, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from studio.gui.workers import Outcome, TaskThread

SCAN_FILTER = "Scans (*.stl *.ply *.obj *.off *.xyz *.txt *.pts *.csv *.asc);;All files (*)"
ACTOR_NAME = "compare-scan"
COLOURS = ("distance to the design (mm)", "distance to the target (mm)")


def compare_job(scan_path: str, document: Any, max_points: int = 6000):
    """Solve ``document``, read and align the scan: ("ok", Comparison) or
    ("refused", one line) for bad input (runs in the worker thread)."""
    from studio.assembly.compare import compare, read_scan
    from studio.assembly.report import solve_document
    from studio.assembly.simulate import simulate
    from studio.cli import one_line
    from studio.design.surfaces import resolve_surface
    from studio.geometry.errors import StudioInputError

    try:
        if document is None:
            return "refused", "no design is shown to compare with"
        scan = read_scan(scan_path, max_points=max_points)
        surface = resolve_surface(document.design.surface)
        solved = solve_document(document, simulate(document, surface=surface), surface)
        return "ok", compare(scan, solved, surface)
    except StudioInputError as exc:
        return "refused", one_line(exc)


def summary(result) -> str:
    """The figures of a Comparison as a few lines of text."""
    d = result.to_dict()
    a = d["alignment"]

    def fig(name, f):
        return f"{name}: n/a" if f is None else (
            f"{name}: RMS {f['rms']:.4g} mm, 95th percentile {f['p95']:.4g} mm, "
            f"max {f['max']:.4g} mm")

    def pct(v):
        return "n/a" if v is None else f"{100 * v:.3f} %"

    return "\n".join([
        f"aligned {d['points']} points: rotation {a['angle']:.4g} rad, residual "
        f"{a['residual']:.4g} mm",
        fig("to the design", d["distance_to_design"]),
        fig("to the target", d["distance_to_target"]),
        f"delta_C from the scan {pct(d['delta_C'])} (model {pct(d['delta_C_model'])}), "
        f"{100 * d['centroid_coverage']:.0f} % of the centroid measured",
    ])


class CompareDialog(QDialog):
    """Pick a scan, compare it in a worker, colour it by distance in the view."""

    computed = Signal(object)  # the worker's Outcome (tests)

    def __init__(self, view, document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Compare with scan")
        self.setObjectName("compare-dialog")
        self.view = view
        self._document = document
        self.result = None  # the last Comparison
        self._thread: TaskThread | None = None
        self.path_edit = QLineEdit()
        self.path_edit.setPlaceholderText("STL, PLY, OBJ mesh or XYZ / PLY point cloud, in mm")
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._browse)
        self.colour = QComboBox()
        self.colour.addItems(COLOURS)
        self.colour.setToolTip("colour the scan points by their distance to the assembled "
                               "ribbons or to the target surface")
        self.colour.currentIndexChanged.connect(lambda _: self._draw())
        self.compare_button = QPushButton("Compare")
        self.compare_button.clicked.connect(self.start)
        self.figures = QLabel("choose a scan of the built part")
        self.figures.setWordWrap(True)
        row = QHBoxLayout()
        row.addWidget(self.path_edit, 1)
        row.addWidget(browse)
        buttons = QHBoxLayout()
        buttons.addWidget(self.colour, 1)
        buttons.addWidget(self.compare_button)
        layout = QVBoxLayout(self)
        layout.addLayout(row)
        layout.addLayout(buttons)
        layout.addWidget(self.figures)
        self.finished.connect(self._cleanup)

    def _browse(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Scan of the built part", "", SCAN_FILTER)
        if path:
            self.path_edit.setText(path)

    def start(self) -> None:
        """Compare the chosen scan with the shown design in a worker thread."""
        if self._thread is not None:
            return
        path = self.path_edit.text().strip()
        if not path:
            self.figures.setText("choose a scan file first")
            return
        document = self._document()
        self.compare_button.setEnabled(False)
        self.figures.setText("solving the design and aligning the scan…")
        self._thread = thread = TaskThread(lambda: compare_job(path, document),
                                           "compare-scan", self)
        thread.done.connect(self._done)
        thread.finished.connect(thread.deleteLater)
        thread.start()

    def _done(self, outcome: Outcome) -> None:
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.wait()
        self.compare_button.setEnabled(True)
        if not outcome.ok:
            self.figures.setText(f"comparison failed: {outcome.error.splitlines()[-1]}")
        else:
            status, value = outcome.result
            if status == "ok":
                self.result = value
                self.figures.setText(summary(value))
                self._draw()
            else:
                self._cleanup()  # the old scan's colours would belong to no figures
                self.figures.setText(f"refused: {value}")
        self.computed.emit(outcome)

    def distances(self) -> np.ndarray | None:
        """The distances (mm) the points are coloured by, or None."""
        if self.result is None:
            return None
        if self.colour.currentIndex() == 1 and self.result.to_target is not None:
            return self.result.to_target
        return self.result.to_design

    def _draw(self) -> None:
        d = self.distances()
        if d is None:
            return
        plotter = self.view.plotter
        self._remove()
        import pyvista as pv

        cloud = pv.PolyData(np.ascontiguousarray(self.result.points))
        cloud["distance (mm)"] = d
        plotter.add_mesh(cloud, name=ACTOR_NAME, scalars="distance (mm)", cmap="viridis",
                         point_size=4, render_points_as_spheres=False,
                         scalar_bar_args={"title": COLOURS[self.colour.currentIndex()]})
        self.view.render()

    def _cleanup(self, _result: int = 0) -> None:
        if self._thread is not None:
            self._thread.wait()
            self._thread = None
        if self.result is not None:
            self._remove()
            self.view.render()
        self.result = None

    def _remove(self) -> None:
        """Take the scan's points and their colour bar out of the view."""
        plotter = self.view.plotter
        plotter.remove_actor(ACTOR_NAME, render=False)
        for title in COLOURS:
            if title in plotter.scalar_bars:
                plotter.remove_scalar_bar(title, render=False)


class _OnClose(QObject):
    """Closes the dialog (waiting for its worker, taking its points out of
    the view) when the main window closes, so that no thread outlives it and
    no actor outlives the view; main_window.py need not know of it."""

    def __init__(self, dialog: CompareDialog, parent: QObject) -> None:
        super().__init__(parent)
        self._dialog = dialog

    def eventFilter(self, _watched: QObject, event: QEvent) -> bool:
        if event.type() == QEvent.Type.Close:
            self._dialog.close()
            self._dialog._cleanup()
        return False


def open_compare_dialog(window) -> CompareDialog:
    """Open (or raise) the window's Compare with scan dialog."""
    dialog = getattr(window, "compare_dialog", None)
    if dialog is None:
        dialog = CompareDialog(window.view3d, lambda: window.shown_document, window)
        window.compare_dialog = dialog
        window.installEventFilter(_OnClose(dialog, window))
    dialog.show()
    dialog.raise_()
    return dialog
