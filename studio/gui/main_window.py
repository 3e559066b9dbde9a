"""The main window: docks, menus, and the one place where state meets widgets.

Data flow: an edit (handle drag, surface, settings, apply best) becomes an
undo command that replaces the document in :class:`AppState`; the state's
``documentChanged`` posts a snapshot to the live-solve worker (throttled);
its result comes back on the GUI thread and is drawn. ``_connect_state`` is
the only place where state signals are wired to widgets.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QCloseEvent, QGuiApplication, QKeySequence, QUndoStack
from PySide6.QtWidgets import (
    QAbstractItemView,
    QApplication,
    QCheckBox,
    QDockWidget,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QProgressDialog,
    QScrollArea,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from studio import workspace
from studio.gui import help as studio_help
from studio.gui.capture import screenshot
from studio.gui.commands import SetDocumentCommand, move_point_command
from studio.gui.compare_dialog import open_compare_dialog
from studio.gui.layout_view import LayoutView
from studio.gui.live import LiveRequest, LiveResult, LiveSolve, ProcessLiveSolve
from studio.gui.log_dock import LogView, MessageLog
from studio.gui.log_dock import install as install_log
from studio.gui.optimize_panel import OptimizePanel
from studio.gui.point_editor import PointEditor
from studio.gui.project import Autosave, RecentFiles, atomic_write, data_dir
from studio.gui.release_player import ReleasePlayer
from studio.gui.settings_dialog import SettingsDialog
from studio.gui.state import AppState
from studio.gui.surface_panel import SurfacePanel
from studio.gui.view3d import View3D
from studio.gui.width_editor import WidthProfileBar, WidthProfileEditor
from studio.gui.workers import LatestRequestWorker, Outcome, TaskThread

APP_NAME = "Buckle Studio"
THROTTLE_MS = 30  # at most ~33 snapshots/s go to the solver while dragging
MOVE_COALESCE_MS = 25  # a dragged handle's moves are applied at most every this often
#: while a handle is dragged, each solve request moves the point at most a
#: step from the last requested design: the live process warm-starts from that
#: design's solution, which succeeds (~30 ms) for a move of about 1-2 % of the
#: domain's size and falls back to a full solve (150-400 ms) for several %. The
#: step adapts: it grows after a quick solve and halves after a slow one
#: (a fallback), between these fractions of the domain's size.
DRAG_STEP_FRACTION = 0.015  # the first step of a drag
SURFACE_GRID_N = 32  # the translucent target in 3D: enough to read its shape, cheap to fill
DRAG_STEP_RANGE = (0.005, 0.02)
DRAG_QUICK_SOLVE_S = 0.2  # quicker: the warm start worked (a fallback takes longer)
DRAG_MAX_STEPS = 25  # further behind than this many steps: jump (one full solve)
FILE_FILTER = "Buckle Studio project (*.json);;All files (*)"
BUSY_AFTER_MS = 250  # a solve slower than this shows the busy indicator


def _best_lines(request) -> list:
    """Target centroid lines of an optimizer's best design (worker thread)."""
    doc, best_design, best_x = request
    return workspace.best_lines(doc, best_design, best_x)


class _LoggedCall:
    """The live solve, with the traceback of an unexpected failure logged.

    A design that cannot be built is expected (DesignProblem: its message is
    shown); anything else is a bug whose traceback the worker would reduce to
    one line, so it goes to the log (the Messages dock) on its way through.
    """

    def __init__(self, fn) -> None:
        self.fn = fn

    def __call__(self, request: LiveRequest) -> LiveResult:
        try:
            return self.fn(request)
        except workspace.DesignProblem:
            raise
        except Exception:
            logging.getLogger("studio.gui.live").exception("the live solve failed unexpectedly")
            raise


def _scrolled(widget: QWidget) -> QScrollArea:
    """``widget`` in a scroll area: a short dock scrolls instead of overlapping rows."""
    area = QScrollArea()
    area.setWidget(widget)
    area.setWidgetResizable(True)
    area.setFrameShape(QScrollArea.Shape.NoFrame)
    area.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    return area


#: what each readout row means, with its unit (the rows' tooltips)
READOUT_TIPS = {
    "delta_C": "δC (eq. 9): distance between the assembled and the target centroid lines, "
               "relative to the target's distance from the centre O, in %",
    "delta_e3": "δe3* (eq. 10): difference of the tangent e3 between the assembled and the "
                "target ribbon, relative to the target's, in %",
    "delta_e1": "δe1* (eq. 10): difference of the section normal e1 between the assembled "
                "and the target ribbon, relative to the target's, in %",
    "delta_theta": "δθ (eq. 11): twist angle error Σ|θ − θ*| / Σ|θ*|, in %; a diagnostic, "
                   "not part of δ̄; – for an untwisted target (a meridian)",
    "delta": "δ̄ (eq. 12): the weighted mean error w_C δC + w_e3 δe3* + w_e1 δe1*, in % "
             "(weights in Settings ▸ Design settings)",
    "max_strain": "largest strain in the assembled ribbons, in %: the material must stay "
                  "elastic (polyimide: below about 1 %)",
    "stable": "whether the assembled shape is a stable equilibrium (no negative stiffness)",
    "time": "wall time of the last assembly solve, ms; 'warm start' when it started from "
            "the previous solution",
    "rate": "shapes drawn per second while a handle is dragged",
}


class ErrorReadout(QWidget):
    """δC, δe3*, δe1*, δθ, δ̄ in %, max strain, stability, solve time.

    It always says which design its numbers belong to: after a failed design
    or solve the numbers are cleared and the failure is written in their
    place; while a newer design is being solved they are greyed and marked
    stale.
    """

    ROWS = (
        ("delta_C", "δC"),
        ("delta_e3", "δe3*"),
        ("delta_e1", "δe1*"),
        ("delta_theta", "δθ"),
        ("delta", "δ̄"),
    )
    #: the per-ribbon table's columns (key in the errors, header)
    RIBBON_COLUMNS = (
        ("ribbon", "ribbon"),
        ("delta", "δ̄"),
        ("delta_C", "δC"),
        ("delta_e3", "δe3*"),
        ("delta_e1", "δe1*"),
        ("delta_theta", "δθ"),
    )

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        outer = QVBoxLayout(self)
        outer.setContentsMargins(4, 4, 4, 4)
        self.status = QLabel("")
        self.status.setObjectName("readout.status")
        self.status.setWordWrap(True)
        self.status.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.status.setVisible(False)
        outer.addWidget(self.status)
        form = QFormLayout()
        form.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
        outer.addLayout(form)
        # a framework's ribbons are solved apart: each one's errors (eq. 21 is their mean)
        self.ribbon_table = QTableWidget(0, len(self.RIBBON_COLUMNS))
        self.ribbon_table.setObjectName("readout.ribbons")
        self.ribbon_table.setHorizontalHeaderLabels([t for _, t in self.RIBBON_COLUMNS])
        self.ribbon_table.verticalHeader().setVisible(False)
        self.ribbon_table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.ribbon_table.horizontalHeader().setSectionResizeMode(
            QHeaderView.ResizeMode.ResizeToContents)
        self.ribbon_table.setToolTip("each ribbon's errors, in %; the δ̄ above is their mean "
                                     "(eq. 21)")
        self.ribbon_table.setVisible(False)
        outer.addWidget(self.ribbon_table)
        outer.addStretch(1)
        self.labels: dict[str, QLabel] = {}
        for key, text in (*self.ROWS, ("max_strain", "max strain"), ("stable", "stable"),
                          ("time", "solve time"), ("rate", "updates")):
            label = QLabel("–")
            label.setObjectName(f"readout.{key}")
            label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
            label.setToolTip(READOUT_TIPS[key])
            name = QLabel(text)
            name.setToolTip(READOUT_TIPS[key])
            form.addRow(name, label)
            self.labels[key] = label
        self.failed = False
        self.failure_message = ""  # the failure shown in place of the numbers
        self.stale = False
        self._greyed = False
        self._status_shown = ("", "")

    def show_result(self, result: LiveResult) -> None:
        """The numbers of an assembled design (the one on screen)."""
        for key, _ in self.ROWS:
            value = result.errors.get(key)
            ok = value is not None and value == value  # NaN: undefined (e.g. no Frenet frame)
            self.labels[key].setText(f"{100 * value:.2f} %" if ok else "–")
        strain = result.max_strain
        self.labels["max_strain"].setText("–" if strain is None else f"{100 * strain:.3f} %")
        stable = result.stable
        self.labels["stable"].setText("–" if stable is None else ("yes" if stable else "NO"))
        warm = " (warm start)" if result.warm else ""
        self.labels["time"].setText(f"{1000 * result.solve_seconds:.0f} ms{warm}")
        self._show_ribbons(result.ribbon_errors)
        self.failed = False
        self._set_status("")
        self.set_stale(False)

    def show_failure(self, message: str) -> None:
        """The design on screen failed: no numbers, the reason in their place."""
        for key in ("delta_C", "delta_e3", "delta_e1", "delta_theta", "delta", "max_strain",
                    "stable", "time"):
            self.labels[key].setText("–")
        self._show_ribbons([])
        self.failed = True
        self.failure_message = message
        self.stale = False
        self._set_status(message, "#b00000")
        self._grey(False)

    def _show_ribbons(self, rows: list[dict[str, float]]) -> None:
        """Each ribbon's errors in %, one row per ribbon (hidden when there are none)."""
        table = self.ribbon_table
        table.setRowCount(len(rows))
        header = table.horizontalHeader()
        # columns sized once for the whole table: sized to their contents while
        # filled, the header measured every row of a column again at each cell
        # set (23 ms a live update of an 8-ribbon framework)
        header.setSectionResizeMode(QHeaderView.ResizeMode.Fixed)
        try:
            for r, errors in enumerate(rows):
                for c, (key, _) in enumerate(self.RIBBON_COLUMNS):
                    if key == "ribbon":
                        text = f"R{r + 1}"
                    else:
                        v = errors.get(key)
                        text = f"{100 * v:.2f}" if v is not None and v == v else "–"
                    item = table.item(r, c)
                    if item is None:
                        table.setItem(r, c, QTableWidgetItem(text))
                    elif item.text() != text:
                        item.setText(text)
        finally:
            header.setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        table.setVisible(bool(rows))
        if rows:
            # tall enough for every row: the dock scrolls, not a table inside it
            table.resizeRowsToContents()
            height = (table.horizontalHeader().height() + 2 * table.frameWidth()
                      + sum(table.rowHeight(r) for r in range(len(rows))))
            table.setFixedHeight(height)

    def ribbon_rows(self) -> list[list[str]]:
        """The per-ribbon table as shown (text of each cell, row by row)."""
        t = self.ribbon_table
        return [[t.item(r, c).text() for c in range(t.columnCount())]
                for r in range(t.rowCount())]

    def show_unsolved(self, message: str) -> None:
        """Geometry only (no assembly asked for): no numbers, say so."""
        self.show_failure(message)
        self._set_status(message, "#505050")

    def set_stale(self, stale: bool) -> None:
        """Grey the numbers while they belong to an earlier design than the one edited."""
        if self.failed:
            return
        self.stale = bool(stale)
        self._grey(self.stale)
        if self.stale:
            self._set_status("stale: these numbers are of the previous design; solving the "
                             "current one…", "#707070")
        elif not self.failed:
            self._set_status("")

    def _grey(self, on: bool) -> None:
        if on == self._greyed:  # a style sheet re-polishes the label: only on a change
            return
        self._greyed = on
        for label in self.labels.values():
            label.setStyleSheet("color: #909090" if on else "")

    def _set_status(self, text: str, colour: str = "#202020") -> None:
        if (text, colour) == self._status_shown:  # every live result passes here
            return
        self._status_shown = (text, colour)
        self.status.setText(text)
        self.status.setToolTip(text)
        self.status.setStyleSheet(f"color: {colour}")
        self.status.setVisible(bool(text))

    def show_rate(self, per_second: float) -> None:
        self.labels["rate"].setText(f"{per_second:.1f} /s")


class MainWindow(QMainWindow):
    """Buckle Studio's window."""

    liveApplied = Signal(object)  # LiveResult drawn (tests, --screenshot)
    exportFinished = Signal(object)  # Outcome
    profileComputed = Signal(object)  # Outcome of the moment profile (tests)

    def __init__(
        self,
        *,
        synchronous: bool = False,
        settings: QSettings | None = None,
        recovery_path: Path | None = None,
        autosave_ms: int | None = None,
        offer_recovery: bool = True,
        solve: bool = True,
    ) -> None:
        super().__init__()
        self._solve = solve  # False: draw target and precursor only (tests of files etc.)
        self.setWindowTitle(f"untitled[*] — {APP_NAME}")
        self._fit_to_screen(1500, 920)
        self.settings = settings if settings is not None else QSettings()
        self.recent = RecentFiles(self.settings)
        self.state = AppState(self)
        self.undo_stack = QUndoStack(self)
        # synchronous (tests, scripting): solve in this thread; otherwise one worker
        # thread feeding one child process (see studio.gui.live)
        self._live_fn = LiveSolve() if synchronous else ProcessLiveSolve()
        self.live = LatestRequestWorker(_LoggedCall(self._live_fn), synchronous=synchronous,
                                        parent=self)
        # the best design's target lines: a framework's build takes seconds, so
        # it runs on its own thread (latest best wins) and never blocks the window
        self._best_worker = LatestRequestWorker(_best_lines, synchronous=synchronous,
                                                parent=self)
        self._best_worker.finished.connect(self._best_ready)
        self._drag_id = 0
        self._dragging = False
        self._profile_dragging = False  # a width handle is held
        self._drag_index: int | None = None
        self._drag_step_mm = 0.0
        self._drag_size_mm = 0.0
        self._posted_point: Any = None  # (y, z) of the dragged point last sent to solve
        self._pending_doc: Any = None
        self._last_result: LiveResult | None = None
        self._apply_times: list[float] = []
        self._export_thread: TaskThread | None = None
        self._profile_thread: TaskThread | None = None
        self._profile_progress: QProgressDialog | None = None
        self._closing = False
        #: the document the layout, 3D view and Errors panel describe (None: nothing yet)
        self.shown_document: Any = None
        # the failures this drag has logged: a drag along the rim alternating between
        # two reasons logged each again at every switch
        self._logged_failures: tuple[int, set[str]] = (-1, set())
        self.messages = MessageLog(self)
        install_log(self.messages, self._notify_unexpected)

        self.throttle = QTimer(self, objectName="live-throttle")
        self.throttle.setSingleShot(True)
        self.throttle.setInterval(THROTTLE_MS)
        self.throttle.timeout.connect(self._post_pending)
        self._pending_move: tuple[int, float, float] | None = None
        self._move_timer = QTimer(self, objectName="move-coalesce")
        self._move_timer.setSingleShot(True)
        self._move_timer.setInterval(MOVE_COALESCE_MS)
        self._move_timer.timeout.connect(self._flush_move)

        self.view3d = View3D(self)
        # the release path's slider and Play/Pause sit under the 3D view (issue 17)
        self.release_player = ReleasePlayer(
            self.view3d, lambda: self.shown_document, self.messages,
            redraw=lambda: self._draw(self._last_result) if self._last_result else None,
            status=lambda text: self.statusBar().showMessage(text, 8000))
        centre = QWidget(objectName="view3d-area")
        centre_box = QVBoxLayout(centre)
        centre_box.setContentsMargins(0, 0, 0, 0)
        centre_box.setSpacing(0)
        centre_box.addWidget(self.view3d, 1)
        centre_box.addWidget(self.release_player)
        self.setCentralWidget(centre)
        self.layout_view = LayoutView()
        self.precursor_toggle = QCheckBox("show flat precursor (mm)")
        self.precursor_toggle.toggled.connect(self.layout_view.show_precursor)
        layout_box = QWidget()
        lb = QVBoxLayout(layout_box)
        lb.setContentsMargins(2, 2, 2, 2)
        lb.addWidget(self.layout_view, 1)
        self.point_editor = PointEditor()
        lb.addWidget(self.point_editor)
        # the width profile's handles live in the layout's scene, its controls under it
        self.width_editor = WidthProfileEditor(self.layout_view)
        self.width_bar = WidthProfileBar()
        lb.addWidget(self.width_bar)
        lb.addWidget(self.precursor_toggle)
        self.surface_panel = SurfacePanel()
        self.optimize_panel = OptimizePanel(self._build_problem)
        self.readout = ErrorReadout()
        self.log_view = LogView(self.messages)
        self.docks: dict[str, QDockWidget] = {}
        self._dock("Surface", self.surface_panel, Qt.DockWidgetArea.LeftDockWidgetArea)
        self._dock("Layout (YZ, mm)", layout_box, Qt.DockWidgetArea.LeftDockWidgetArea)
        # the right-hand docks scroll rather than squeeze at 1280 x 720
        right = Qt.DockWidgetArea.RightDockWidgetArea
        self._dock("Optimize", _scrolled(self.optimize_panel), right)
        self._dock("Errors", _scrolled(self.readout), right)
        self._dock("Messages", self.log_view, Qt.DockWidgetArea.BottomDockWidgetArea)
        self.resizeDocks([self.docks["Surface"], self.docks["Layout (YZ, mm)"]], [300, 520],
                         Qt.Orientation.Vertical)
        self.resizeDocks([self.docks["Surface"], self.docks["Optimize"]], [400, 380],
                         Qt.Orientation.Horizontal)
        # the side columns run the full height; the log sits under the 3D view only
        self.setCorner(Qt.Corner.BottomLeftCorner, Qt.DockWidgetArea.LeftDockWidgetArea)
        self.setCorner(Qt.Corner.BottomRightCorner, Qt.DockWidgetArea.RightDockWidgetArea)
        self.resizeDocks([self.docks["Messages"]], [110], Qt.Orientation.Vertical)
        # opaque: a status bar that paints on the window's background makes
        # every message and each frame of the busy bar's animation repaint the
        # top-level, which (it holds the 3D view's GL widget) Qt composites
        # through OpenGL: 17 ms of software GL each (1 ms opaque, docs/gui.md).
        # The docks and the 3D view's widget are opaque for the same reason.
        self.statusBar().setAutoFillBackground(True)
        self.statusBar().showMessage("ready")
        self.busy_bar = QProgressBar(objectName="solve-busy")
        self.busy_bar.setRange(0, 0)  # indeterminate: a solve is running
        self.busy_bar.setMaximumWidth(120)
        self.busy_bar.setToolTip("the live solve is still running: the shape drawn is behind "
                                 "the mouse")
        self.busy_bar.setVisible(False)
        # in a holder of fixed size: shown and hidden at every update of a drag,
        # the bar itself as the status bar's widget had the status bar rebuild
        # its layout and the window relay out and repaint all of itself each
        # time (~17 ms of GL compositing); a fixed-size parent stops that there
        holder = QWidget(objectName="solve-busy-holder")
        box = QHBoxLayout(holder)
        box.setContentsMargins(0, 0, 0, 0)
        box.addWidget(self.busy_bar)
        holder.setFixedSize(self.busy_bar.maximumWidth(), self.busy_bar.sizeHint().height())
        self.statusBar().addPermanentWidget(holder)

        self._build_menus()
        self._connect_state()

        self.autosave = Autosave(recovery_path or data_dir() / "recovery.json",
                                 **({} if autosave_ms is None else {"interval_ms": autosave_ms}),
                                 parent=self)
        self.autosave.start(self._autosave_payload)
        self._offer_recovery = offer_recovery

    # -- construction --------------------------------------------------------
    def _fit_to_screen(self, width: int, height: int) -> None:
        """Open at ``width`` x ``height`` px, or at the screen's available size when
        that is smaller: a 1500 x 920 window on a 1280 x 720 screen (no window manager
        to shrink it, as under Xvfb or a bare VNC session) hid the Optimize and
        Errors docks past the screen's edge."""
        # not self.screen(): PySide can end up owning the QScreen it returns and
        # delete it at a later garbage collection, a crash far from here
        # (pyvistaqt's rwi.py, invariant 4)
        screen = QGuiApplication.primaryScreen()
        if screen is None:
            self.resize(width, height)
            return
        room = screen.availableGeometry()
        fits = width <= room.width() and height <= room.height()
        self.resize(min(width, room.width()), min(height, room.height()))
        if not fits:  # a window manager also takes its frame off the available size
            self.setWindowState(self.windowState() | Qt.WindowState.WindowMaximized)

    def _dock(self, title: str, widget: QWidget, area: Qt.DockWidgetArea) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(title)
        # opaque, like the status bar: a repaint inside the dock then stops at
        # the dock instead of repainting the window under it (see __init__)
        dock.setAutoFillBackground(True)
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        self.docks[title] = dock
        return dock

    def _action(self, menu, text: str, slot, shortcut=None) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(shortcut)
        action.triggered.connect(slot)
        menu.addAction(action)
        return action

    def _build_menus(self) -> None:
        bar = self.menuBar()
        f = bar.addMenu("&File")
        self.new_action = self._action(f, "&New", self.file_new, QKeySequence.StandardKey.New)
        self.open_action = self._action(f, "&Open…", self.file_open, QKeySequence.StandardKey.Open)
        self.recent_menu = f.addMenu("Open &recent")
        self.recent_menu.aboutToShow.connect(self._fill_recent)
        self.save_action = self._action(f, "&Save", self.file_save, QKeySequence.StandardKey.Save)
        self.save_as_action = self._action(f, "Save &as…", self.file_save_as,
                                           QKeySequence.StandardKey.SaveAs)
        export = f.addMenu("&Export")
        self.export_action = self._action(export, "DXF, STL and report…", self.file_export)
        self.compare_action = self._action(f, "&Compare with scan…",
                                           lambda _=False: open_compare_dialog(self))
        f.addSeparator()
        self._action(f, "&Quit", self.close, QKeySequence.StandardKey.Quit)

        e = bar.addMenu("&Edit")
        self.undo_action = self.undo_stack.createUndoAction(self, "&Undo")
        self.undo_action.setShortcut(QKeySequence.StandardKey.Undo)
        self.redo_action = self.undo_stack.createRedoAction(self, "&Redo")
        self.redo_action.setShortcut(QKeySequence.StandardKey.Redo)
        e.addAction(self.undo_action)
        e.addAction(self.redo_action)

        v = bar.addMenu("&View")
        for name in ("top", "side", "iso"):
            self._action(v, f"Camera: {name}", lambda _=False, n=name: self.view3d.set_camera(n))
        self.thin_layer_action = QAction("Sandwich thin layer", self, checkable=True,
                                         checked=True)
        self.thin_layer_action.setToolTip("the thin full-width layer (eq. 8) under ribbons "
                                          "narrowed by width variables or a width profile")
        self.thin_layer_action.toggled.connect(self.view3d.set_thin_layer_visible)
        v.addAction(self.thin_layer_action)
        v.addSeparator()
        self._action(v, "Save screenshot…", self.save_screenshot)
        v.addSeparator()
        for dock in self.docks.values():
            v.addAction(dock.toggleViewAction())

        s = bar.addMenu("&Settings")
        self.settings_action = self._action(s, "Design settings…", self.edit_settings)

        h = bar.addMenu("&Help")
        self.help_action = self._action(h, "Buckle Studio &help", self.show_help,
                                        QKeySequence.StandardKey.HelpContents)
        self.about_action = self._action(h, "&About Buckle Studio", self.show_about)

    def _connect_state(self) -> None:
        """Every connection between the state and the widgets, in one place."""
        st = self.state
        st.documentChanged.connect(self._document_changed)
        st.surfaceChanged.connect(self._surface_changed)
        st.solveFailed.connect(self.statusBar().showMessage)  # "design/solve failed: why"
        st.statusMessage.connect(self.statusBar().showMessage)
        st.pathChanged.connect(self._update_title)
        st.selectionChanged.connect(self.layout_view.set_selected)
        # a caged framework's numeric entry is the selected handle's
        st.selectionChanged.connect(lambda _i: self._sync_points(self.state.document)
                                    if self.state.document is not None else None)
        self.undo_stack.cleanChanged.connect(lambda clean: self.setWindowModified(not clean))
        self.live.finished.connect(self._live_finished)
        self.live.busyChanged.connect(self._busy_changed)
        self.point_editor.pointEdited.connect(self._point_typed)
        self.precursor_toggle.toggled.connect(lambda _on: self.width_editor.refresh())
        self.width_editor.dragStarted.connect(self._profile_drag_started)
        self.width_editor.profileMoved.connect(self._profile_moved)
        self.width_editor.dragFinished.connect(self._profile_drag_finished)
        self.width_bar.kChanged.connect(self._profile_k_changed)
        self.width_bar.uniformRequested.connect(self.clear_width_profile)
        self.width_bar.momentRequested.connect(self.moment_profile)
        self.layout_view.dragStarted.connect(self._drag_started)
        self.layout_view.pointMoved.connect(self._point_moved)
        self.layout_view.dragFinished.connect(self._drag_finished)
        self.layout_view.clamped.connect(
            lambda name: st.status(f"{name} kept inside the domain D", 2000)
        )
        self.surface_panel.surfaceChosen.connect(self.set_surface)
        self.optimize_panel.bestImproved.connect(self._best_improved)
        self.optimize_panel.applyBestRequested.connect(self.apply_best)
        self.optimize_panel.runFinished.connect(self._run_finished)
        self.optimize_panel.failuresExplained.connect(
            lambda text, reasons: self.messages.add("warning", "optimize", text, reasons)
        )
        # another design drawn: the release path on the slider was the last one's
        self.liveApplied.connect(
            lambda _r: self.release_player.document_changed(self.shown_document))

    # -- start-up ------------------------------------------------------------
    def load_initial(self, target: str | None = None) -> None:
        """Open a project file or a preset (default: hemisphere), or a recovery."""
        if self._offer_recovery and self._maybe_recover():
            return
        if target and Path(target).suffix == ".json" and Path(target).exists():
            if self.open_path(Path(target)):
                return
        name = target or workspace.DEFAULT_PRESET
        try:
            doc = workspace.preset_document(name)
        except Exception as exc:
            logging.getLogger(__name__).error("cannot load %r", name, exc_info=exc)
            QMessageBox.warning(self, APP_NAME, f"Cannot load {name!r}: {exc}")
            doc = workspace.preset_document(workspace.DEFAULT_PRESET)
            name = workspace.DEFAULT_PRESET
        self._replace_document(doc, None)
        self.surface_panel.select_preset(name)

    def _maybe_recover(self) -> bool:
        pending = self.autosave.pending()
        if pending is None:
            return False
        text, origin = pending
        answer = QMessageBox.question(
            self, APP_NAME,
            "Buckle Studio did not close properly last time.\n"
            "Recover the unsaved design from the autosave?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
        )
        if answer != QMessageBox.StandardButton.Yes:
            self.autosave.discard()
            return False
        try:
            doc = workspace.document_from_json(text)
        except workspace.DocumentProblem as exc:
            QMessageBox.warning(self, APP_NAME, f"The autosave cannot be read:\n{exc}")
            self.autosave.discard()
            return False
        self._replace_document(doc, origin)
        # recovered changes are unsaved: an empty step keeps the window dirty
        self.undo_stack.push(SetDocumentCommand(self.state, doc, "Recover autosave"))
        self.undo_stack.resetClean()
        self.setWindowModified(True)
        return True

    # -- documents -----------------------------------------------------------
    def _replace_document(self, doc: Any, path: Path | None) -> None:
        """A new or opened document: no undo history, clean."""
        self.undo_stack.clear()
        self.state.set_document(doc)
        self.state.set_path(path)
        self.undo_stack.setClean()
        self.setWindowModified(False)
        # the same surface as before emits no surfaceChanged: the gallery must still
        # mark this document's preset and drop a refusal of an earlier double-click
        self.surface_panel.show_document_surface(workspace.surface_spec_of(doc))

    def _document_changed(self, doc: Any) -> None:
        self._pending_doc = doc
        if not self._dragging:
            # the layout shows the document's own points at once (undo, redo,
            # typed points, apply best), and the numbers of the design before
            # are marked stale until this one is solved
            self._sync_points(doc)
            self.readout.set_stale(self.shown_document is not None)
        if not self._profile_dragging:
            self._sync_profile(doc)
        if self.live.synchronous:
            self._post_pending()
        elif not self.throttle.isActive():
            self.throttle.start()  # throttle, not debounce: a long drag still updates

    def _post_pending(self) -> None:
        doc = self._pending_doc
        if doc is None:
            return
        stepping = self._dragging and not self.live.synchronous
        if stepping and self.live.in_flight >= 2:
            # one solve running and the next step queued behind it: post when
            # one is back. Each step is a short move from the one before it,
            # whose solution the live process warm-starts from, and the
            # process never waits for the GUI to draw.
            return
        request_doc = self._drag_step(doc) if stepping else doc
        if request_doc is doc:
            self._pending_doc = None
        self.live.submit(LiveRequest(request_doc, solve=self._solve))

    def _adapt_drag_step(self, solve_seconds: float) -> None:
        lo, hi = (f * self._drag_size_mm for f in DRAG_STEP_RANGE)
        grow = 1.15 if solve_seconds < DRAG_QUICK_SOLVE_S else 0.5
        self._drag_step_mm = min(hi, max(lo, grow * self._drag_step_mm))

    def _drag_step(self, doc: Any) -> Any:
        """``doc``, or a design on the way to it a short step from the last request."""
        index = self._drag_index
        try:
            target = np.asarray(workspace.sample_points(doc).points[index], dtype=float)
        except Exception:  # noqa: BLE001 - a design without that point: the solve says why
            return doc
        last = self._posted_point
        self._posted_point = target
        if last is None or self._drag_step_mm <= 0.0:
            return doc
        gap = float(np.hypot(*(target - last)))
        if gap <= self._drag_step_mm or gap > DRAG_MAX_STEPS * self._drag_step_mm:
            return doc
        y, z = last + (self._drag_step_mm / gap) * (target - last)
        try:
            stepped = workspace.with_point(doc, index, float(y), float(z))
        except workspace.DesignProblem:
            return doc
        self._posted_point = np.array([y, z])
        return stepped

    def _surface_changed(self, doc: Any) -> None:
        surface = workspace.surface_of(doc)
        X, Y, Z = workspace.surface_grid(surface, n=SURFACE_GRID_N)
        self.view3d.set_surface(X, Y, Z)
        # nothing of the old surface may stay drawn on the new one
        self.view3d.clear_ribbons()
        self.view3d.set_target_lines([], render=False)
        self.view3d.set_best(None)  # an optimiser's best belongs to the old surface
        self.layout_view.set_domain(*workspace.domain_drawing(surface), workspace.rim_snap(surface))
        self.layout_view.set_centroid_lines([])
        self.layout_view.set_cutting_lines([])
        self.layout_view.set_precursor([])
        self.width_editor.set_ribbon(None, self._domain_size())
        self.surface_panel.show_document_surface(workspace.surface_spec_of(doc))

    def _sync_points(self, doc: Any) -> None:
        """Handles and the numeric entry at the document's sample points."""
        try:
            pts = workspace.sample_points(doc)
        except Exception:  # noqa: BLE001 - a design that cannot even place its points: none shown
            self.layout_view.set_points(np.zeros((0, 2)), [], [])
            self.point_editor.set_points(np.zeros((0, 2)), [], [])
            return
        self.layout_view.set_points(pts.points, pts.names, pts.movable, pts.kinds,
                                    pts.partners)
        self.point_editor.set_points(pts.points, pts.names, pts.movable, self.state.selection)

    def _domain_size(self) -> float:
        """Half the largest extent of the domain D (mm)."""
        boundary = np.asarray(self.layout_view._boundary, dtype=float)
        return 0.5 * float(np.ptp(boundary, axis=0).max()) if len(boundary) else 0.0

    def _profile_ribbon(self, result: LiveResult) -> None:
        """The width handles stand on ribbon 0 of the design drawn."""
        line = result.centroid_2d[0] if result.centroid_2d else None
        self.width_editor.set_ribbon(line, self._domain_size())

    def _sync_profile(self, doc: Any) -> None:
        """The width handles and their controls at the document's own profile."""
        takes = doc is not None and workspace.takes_width_profile(doc)
        self.width_bar.setVisible(takes)
        self.width_editor.set_enabled(takes)
        if not takes:
            return
        profile = workspace.width_profile_of(doc)
        if profile is not None and self.width_bar.k_spin.value() != len(profile):
            self.width_bar.k_spin.blockSignals(True)  # the document's k, not a k edit
            self.width_bar.k_spin.setValue(len(profile))
            self.width_bar.k_spin.blockSignals(False)
        self.width_editor.set_profile(profile, self.width_bar.k_spin.value())
        self.width_bar.show_profile(profile, workspace.min_width_of(doc))

    def _live_finished(self, outcome: Outcome) -> None:
        if self._closing:
            return
        doc = getattr(outcome.request, "document", None)
        if not outcome.ok:  # the design itself could not be built: nothing of it to draw
            self._show_failed(doc, f"design failed: {outcome.error}", None)
        else:
            # results arrive in request order (one worker), so each is the newest computed
            result: LiveResult = outcome.result
            if result.solve_error:
                self._show_failed(doc, f"solve failed: {result.solve_error}",
                                  result)
            else:
                self._draw(result)
                if not result.solved:
                    self.readout.show_unsolved("design drawn (not assembled)")
                    self.statusBar().showMessage("design drawn (not assembled)", 3000)
                else:
                    self.state.set_simulation(result, result.document)
                    self.statusBar().showMessage(
                        f"assembled: δ̄ = {100 * result.errors.get('delta', float('nan')):.2f} %",
                        3000,
                    )
            self._last_result = result
            if self._dragging and result.solved and not result.solve_error:
                self._adapt_drag_step(result.solve_seconds)
        self.shown_document = doc
        if doc is not self.state.document and not self._dragging and not self.readout.failed:
            self.readout.set_stale(True)  # a newer design is on its way
        if outcome.ok:
            self.liveApplied.emit(outcome.result)
        if self._pending_doc is not None and (self._dragging or not self.live.busy):
            self._post_pending()  # the next step of a drag

    def _show_failed(self, doc: Any, message: str, result: LiveResult | None) -> None:
        """A design that failed is shown as failed, not as the last one that worked.

        The assembled ribbons of an earlier design are taken away and the
        reason takes the numbers' place; the target lines and layout are the
        failed design's own when it could be built (a solve failure), and
        cleared when it could not.
        """
        self.view3d.clear_ribbons()
        self.width_bar.show_cut(None, [], 0.0)  # the failed design has no cut widths
        if result is not None:
            self.layout_view.set_centroid_lines(result.centroid_2d)
            self.layout_view.set_cutting_lines(result.cutting_2d)
            self.layout_view.set_precursor(result.precursor, result.thin_precursor)
            self._profile_ribbon(result)
            self.view3d.set_target_lines(result.target_3d, render=False)
        else:
            self.layout_view.set_centroid_lines([])
            self.layout_view.set_cutting_lines([])
            self.layout_view.set_precursor([])
            self.view3d.set_target_lines([], render=False)
        self.view3d.render()
        self.readout.show_failure(message)
        self.state.report_solve_failure(message)
        drag, logged = self._logged_failures
        if drag != self._drag_id:
            drag, logged = self._drag_id, set()
            self._logged_failures = (drag, logged)
        if message not in logged:  # each reason once per drag
            logged.add(message)
            details = []
            if doc is not None:
                details.append(f"surface: {workspace.surface_key(doc)}")
                try:
                    pts = workspace.sample_points(doc)
                    listed = [i for i, m in enumerate(pts.movable) if m]
                    if len(listed) > 8:  # a framework's 64: the selected one and its partners
                        sel = self.state.selection
                        listed = [sel, *pts.partners[sel]] if sel in listed else []
                    details += [f"{pts.names[i]} = ({pts.points[i][0]:.3f}, "
                                f"{pts.points[i][1]:.3f}) mm" for i in listed]
                except Exception:  # noqa: BLE001 - the points themselves may be what failed
                    pass
            self.messages.add("error", "solve", message, details)

    def _notify_unexpected(self, text: str) -> None:
        """One plain line for an exception nobody caught (its traceback is in Messages)."""
        if not self._closing:
            self.statusBar().showMessage(text, 10_000)

    def _busy_changed(self, busy: bool) -> None:
        if not busy:
            self.busy_bar.setVisible(False)
        elif self._last_result is None:
            # the first solve: the 3D view stays empty until it is back, so say
            # so at once rather than "ready" over an empty view
            self.busy_bar.setVisible(True)
            self.statusBar().showMessage("assembling…")
        else:
            QTimer.singleShot(BUSY_AFTER_MS, self, self._show_busy)

    def _show_busy(self) -> None:
        if not self._closing and self.live.busy:
            self.busy_bar.setVisible(True)

    def _draw(self, result: LiveResult) -> None:
        if not self._dragging:
            # the document's points, not the result's: a newer edit may be on its way
            self._sync_points(self.state.document)
        self.layout_view.set_centroid_lines(result.centroid_2d)
        self.layout_view.set_cutting_lines(result.cutting_2d)
        self.layout_view.set_precursor(result.precursor, result.thin_precursor)
        self._profile_ribbon(result)
        self.width_bar.show_cut(*workspace.cut_widths(result.ribbons))
        # one render per applied result: in software GL (Xvfb) a render is the
        # most expensive part of an update
        self.view3d.set_target_lines(result.target_3d, render=False)
        if result.ribbons:
            self.view3d.set_ribbons(result.ribbons, result.wedges, render=False)
            now = time.perf_counter()
            self._apply_times = [t for t in self._apply_times if now - t < 2.0] + [now]
            if len(self._apply_times) > 1:
                span = self._apply_times[-1] - self._apply_times[0]
                self.readout.show_rate((len(self._apply_times) - 1) / max(span, 1e-9))
            self.readout.show_result(result)
        else:
            self.view3d.clear_ribbons()
        self.view3d.render()

    # -- edits ---------------------------------------------------------------
    def _drag_started(self, index: int) -> None:
        self._drag_id += 1
        self._dragging = True
        self._drag_index = index
        self._apply_times = []
        self.view3d.set_fast(True)
        boundary = np.asarray(self.layout_view._boundary, dtype=float)
        size = 0.5 * float(np.ptp(boundary, axis=0).max()) if len(boundary) else 0.0
        self._drag_size_mm = size
        self._drag_step_mm = DRAG_STEP_FRACTION * size
        doc = self.state.document
        self._posted_point = None
        if doc is not None:
            self._posted_point = np.asarray(workspace.sample_points(doc).points[index], dtype=float)
        self.state.set_selection(index)

    def _point_moved(self, index: int, y: float, z: float) -> None:
        """A handle moved under the mouse: the design follows it.

        While a handle is dragged in the studio (not synchronous), the moves
        are coalesced: the newest one is applied at most every
        :data:`MOVE_COALESCE_MS` (the rest of the drag's machinery is
        throttled the same way), because on a framework applying one costs
        the GUI thread ~25 ms (the strategy moves the handle and its mirror
        partners and places every handle again) and a 60 Hz mouse then kept
        it busy with moves nobody saw solved. The release applies the last.
        """
        if self._dragging and not self.live.synchronous:
            self._pending_move = (index, y, z)
            if not self._move_timer.isActive():
                self._move_timer.start()
            return
        self._apply_move(index, y, z)

    def _flush_move(self) -> None:
        move, self._pending_move = self._pending_move, None
        if move is not None:
            self._apply_move(*move)

    def _apply_move(self, index: int, y: float, z: float) -> None:
        doc = self.state.document
        if doc is None:
            return
        try:
            new = workspace.with_point(doc, index, y, z)
        except workspace.DesignProblem as exc:
            self.state.status(str(exc), 3000)
            return
        name = workspace.sample_points(doc).names[index]
        self.undo_stack.push(move_point_command(self.state, new, name, self._drag_id))
        if self._dragging:
            # the symmetry partners follow the dragged handle at once, and an
            # end handle shows where the strategy put it (on the boundary)
            self._sync_points(new)

    def _drag_finished(self, index: int) -> None:  # noqa: ARG002 - the signal's argument
        self._move_timer.stop()
        self._flush_move()  # the released position is the design, not the last one applied
        self._dragging = False
        self._drag_index = None
        self.view3d.set_fast(False)
        if self._pending_doc is not None and not self.throttle.isActive():
            self.throttle.start()  # the released design is solved as it is
        self._drag_id += 1  # the next drag is a new undo step
        if self._logged_failures[0] == self._drag_id - 1:
            # the released design's own solve is still this drag's: logged already
            self._logged_failures = (self._drag_id, self._logged_failures[1])
        self._sync_points(self.state.document)
        if self.shown_document is not self.state.document and not self.readout.failed:
            self.readout.set_stale(True)

    def _profile_drag_started(self, control: int) -> None:  # noqa: ARG002 - the signal's argument
        self._drag_id += 1
        self._profile_dragging = True
        self._apply_times = []
        self.view3d.set_fast(True)

    def _profile_moved(self, control: int, value: float) -> None:
        """A width handle dragged: the design with that control's new w-bar, one
        undo step per drag, solved live like a sample point's drag."""
        doc = self.state.document
        if doc is None:
            return
        try:
            new = workspace.with_profile_control(doc, control, value,
                                            len(self.width_editor.values))
        except workspace.DesignProblem as exc:
            self.state.status(f"width profile refused: {exc}", 5000)
            return
        self.undo_stack.push(SetDocumentCommand(self.state, new, f"Width control {control}",
                                                merge_key=("profile", self._drag_id)))

    def _profile_drag_finished(self, control: int) -> None:  # noqa: ARG002 - the signal's argument
        self._profile_dragging = False
        self.view3d.set_fast(False)
        if self._pending_doc is not None and not self.throttle.isActive():
            self.throttle.start()  # the released profile is solved as it is
        self._drag_id += 1
        self._sync_profile(self.state.document)
        if self.shown_document is not self.state.document and not self.readout.failed:
            self.readout.set_stale(True)

    def _profile_k_changed(self, k: int) -> None:
        """Another number of width controls: the profile resampled (one undo step)."""
        doc = self.state.document
        if doc is None or workspace.width_profile_of(doc) is None:
            self._sync_profile(doc)  # a uniform design: only the handles change
            return
        try:
            new = workspace.with_profile_controls(doc, k)
        except workspace.DesignProblem as exc:
            self._refuse_profile(str(exc))
            return
        self.undo_stack.push(SetDocumentCommand(self.state, new, f"Width profile: k = {k}"))

    def clear_width_profile(self) -> None:
        """Uniform width again (eq. 8), one undo step."""
        doc = self.state.document
        if doc is None or workspace.width_profile_of(doc) is None:
            return
        try:
            new = workspace.with_width_profile(doc, None)
        except workspace.DesignProblem as exc:
            self._refuse_profile(str(exc))
            return
        self.undo_stack.push(SetDocumentCommand(self.state, new, "Uniform width"))

    def moment_profile(self) -> None:
        """The closed-form ("moment") width profile of k controls, computed in a
        worker (about a second) behind a progress dialog that can cancel it; one
        undo step, or a one-line refusal when the closed form does not hold."""
        doc = self.state.document
        if (doc is None or not workspace.takes_width_profile(doc)
                or self._profile_thread is not None):
            return
        k = self.width_bar.k_spin.value()
        progress = QProgressDialog("Computing the moment width profile…", "Cancel", 0, 0, self)
        progress.setWindowModality(Qt.WindowModality.WindowModal)
        progress.setMinimumDuration(300)
        self._profile_progress = progress  # tests cancel it
        self._profile_thread = thread = TaskThread(
            lambda: workspace.moment_profile_document(doc, k), "moment-profile", self)

        def done(outcome: Outcome) -> None:
            # Cancel (the button, Esc) sets the flag; reset() below clears it
            cancelled = progress.wasCanceled()
            progress.reset()
            progress.close()
            progress.deleteLater()
            self._profile_progress = None
            thread.wait()
            thread.deleteLater()
            self._profile_thread = None
            if self._closing:
                return
            if cancelled:
                self.state.status("moment profile cancelled: the design is unchanged", 5000)
            elif not outcome.ok:
                self._refuse_profile(outcome.error)
            elif self.state.document is not doc:
                self.state.status("the design changed while the moment profile was computed: "
                                  "not applied", 5000)
            else:
                self.undo_stack.push(SetDocumentCommand(self.state, outcome.result,
                                                        "Moment width profile"))
                values = workspace.width_profile_of(outcome.result) or ()
                self.state.status("moment width profile: w̄ = "
                                  + ", ".join(f"{v:.2f}" for v in values), 5000)
            self.profileComputed.emit(outcome)

        thread.done.connect(done)
        thread.start()

    def _refuse_profile(self, reason: str) -> None:
        """A width profile the design refuses: one line, in the status bar and Messages."""
        text = f"width profile refused: {workspace.refusal_text(reason).splitlines()[0]}"
        self.state.status(text, 0)
        self.messages.add("warning", "width profile", text)

    def _point_typed(self, index: int, y: float, z: float) -> None:
        """A sample point typed in the numeric entry: one undo step, like a drag."""
        doc = self.state.document
        if doc is None:
            return
        name = workspace.sample_points(doc).names[index]
        if not workspace.point_inside(doc, y, z):
            self.state.status(f"{name} = ({y:.2f}, {z:.2f}) mm is outside the domain D", 5000)
            self._sync_points(doc)
            return
        try:
            new = workspace.with_point(doc, index, y, z)
        except workspace.DesignProblem as exc:
            self.state.status(str(exc), 5000)
            self._sync_points(doc)
            return
        self._drag_id += 1
        self.undo_stack.push(move_point_command(self.state, new, name, self._drag_id))
        self._drag_id += 1

    def set_surface(self, surface: Any, label: str = "surface") -> None:
        """A new target surface with the default design on it (undoable).

        A preset the studio cannot design is refused with the reason: loading
        it would only show a design that does not exist. A typed or drawn
        surface gets the central strategy if it is a surface of revolution and
        the caged one otherwise; it is loaded (the designer sees the surface
        typed) even when that design fails, which is then shown with the reason.
        """
        n_ribbons = workspace.settings_of(self.state.document).n_ribbons
        reason = workspace.design_problem(surface, n_ribbons)
        if reason is not None and isinstance(surface, str):
            text = f"{label} is {reason}"  # "preset arch is not designable yet: needs …"
            self.state.status(text, 0)
            self.messages.add("warning", "surface", text)
            # the refused preset must not stay marked as if it were the one loaded
            self.surface_panel.mark_document_surface(workspace.surface_spec_of(self.state.document))
            self.surface_panel.show_refusal(text)
            return
        try:
            doc = workspace.with_surface(self.state.document, surface)
        except workspace.DesignProblem as exc:
            self.state.status(f"cannot design on this surface: {exc}", 5000)
            return
        self.undo_stack.push(SetDocumentCommand(self.state, doc, f"Surface: {label}"))
        if reason is not None:
            self.surface_panel.show_refusal(f"loaded, but it cannot be designed: {reason}")

    def show_help(self) -> None:
        """F1: the user guide (docs/gui.md) in a help window."""
        studio_help.show_help(self)

    def show_about(self) -> None:
        QMessageBox.about(self, f"About {APP_NAME}", studio_help.about_text())

    def edit_settings(self) -> None:
        dialog = SettingsDialog(workspace.settings_of(self.state.document), self)
        try:
            if dialog.exec() == SettingsDialog.DialogCode.Accepted:  # safe: Qt dialog loop
                self.apply_settings(dialog.value())
        finally:
            dialog.deleteLater()

    def apply_settings(self, settings) -> None:
        try:
            doc = workspace.with_settings(self.state.document, settings)
        except workspace.DesignProblem as exc:
            QMessageBox.warning(self, APP_NAME, f"These settings make no design:\n{exc}")
            return
        self.undo_stack.push(SetDocumentCommand(self.state, doc, "Design settings"))

    # -- optimisation ----------------------------------------------------------
    def _build_problem(self, width_variables: bool):
        return workspace.build_problem(self.state.document, width_variables)

    def _best_improved(self, report) -> None:
        self._best_worker.submit((self.state.document, report.best_design, report.best_x))

    def _best_ready(self, outcome: Outcome) -> None:
        # drawing the best is a nicety; a failure never breaks the run for it
        if not self._closing:
            self.view3d.set_best(outcome.result if outcome.ok else [])

    def apply_best(self, best) -> None:
        try:
            doc = workspace.with_best(self.state.document, best.best_design, best.best_x)
        except workspace.DesignProblem as exc:
            self.state.status(f"cannot apply the best design: {exc}", 5000)
            return
        self.undo_stack.push(SetDocumentCommand(self.state, doc, "Apply best design"))

    def _run_finished(self, outcome: Outcome) -> None:
        if outcome.ok:
            r = outcome.result
            what = "stopped" if r.cancelled else "finished"
            self.state.status(f"optimization {what}: best δ̄ = {100 * r.best_fitness:.2f} %", 0)
        else:
            self.state.status(f"optimization failed: {outcome.error}", 0)
            self.messages.add("error", "optimize", f"optimization failed: {outcome.error}")

    # -- files ---------------------------------------------------------------
    def _update_title(self, path: Path | None) -> None:
        name = path.name if path is not None else "untitled"
        self.setWindowTitle(f"{name}[*] — {APP_NAME}")
        self.setWindowFilePath(str(path) if path else "")

    def maybe_save(self) -> bool:
        """Ask before losing changes; False if the user cancelled."""
        if self.undo_stack.isClean() and not self.isWindowModified():
            return True
        answer = QMessageBox.question(
            self, APP_NAME, "The design has unsaved changes. Save them?",
            QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel,
        )
        if answer == QMessageBox.StandardButton.Save:
            return self.file_save()
        return answer == QMessageBox.StandardButton.Discard

    def file_new(self) -> None:
        if self.maybe_save():
            self._replace_document(workspace.preset_document(workspace.DEFAULT_PRESET), None)
            self.surface_panel.select_preset(workspace.DEFAULT_PRESET)

    def file_open(self) -> None:
        if not self.maybe_save():
            return
        path, _ = QFileDialog.getOpenFileName(self, "Open project", "", FILE_FILTER)
        if path:
            self.open_path(Path(path))

    def open_path(self, path: Path) -> bool:
        """Read a project; on any problem show it and change nothing."""
        try:
            doc = workspace.read_document(Path(path))
        except workspace.DocumentProblem as exc:
            QMessageBox.critical(self, APP_NAME, f"Cannot open {Path(path).name}:\n{exc}")
            return False
        self._replace_document(doc, Path(path))
        self.recent.add(Path(path))
        self.state.status(f"opened {path}")
        return True

    def file_save(self) -> bool:
        if self.state.path is None:
            return self.file_save_as()
        return self.save_to(self.state.path)

    def file_save_as(self) -> bool:
        path, chosen = QFileDialog.getSaveFileName(self, "Save project", "design.json",
                                                   FILE_FILTER)
        if not path:
            return False
        path = Path(path)
        # a name typed without an extension is a project file: "good" -> good.json
        # (only an explicit "All files" choice with a suffix keeps its own name)
        if path.suffix.lower() != ".json" and not (chosen.startswith("All") and path.suffix):
            path = path.with_name(path.name + ".json")
        return self.save_to(path)

    def save_to(self, path: Path) -> bool:
        try:
            atomic_write(Path(path), workspace.document_to_json(self.state.document))
        except (OSError, ValueError) as exc:  # ValueError: fileio refuses a FIFO/device/folder
            QMessageBox.critical(self, APP_NAME, f"Cannot save {path}:\n{exc}")
            return False
        self.state.set_path(Path(path))
        self.undo_stack.setClean()
        self.setWindowModified(False)
        self.recent.add(Path(path))
        self.autosave.discard()
        self.state.status(f"saved {path}")
        return True

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for p in self.recent.paths():
            action = self.recent_menu.addAction(str(p))
            action.triggered.connect(
                lambda _=False, p=p: self.maybe_save() and self.open_path(p)
            )
        if not self.recent.paths():
            self.recent_menu.addAction("(none)").setEnabled(False)

    def _autosave_payload(self):
        if self.undo_stack.isClean() and not self.isWindowModified():
            return None
        return workspace.document_to_json(self.state.document), self.state.path

    def file_export(self) -> None:
        failure = self.readout.failure_message if self.readout.failed else ""
        if self.shown_document is self.state.document and failure.startswith("design failed"):
            # nothing to write: say so now, not after the user has picked a folder
            text = f"cannot export: {failure}"
            self.messages.add("error", "export", text)
            self.state.status(text, 0)
            return
        folder = QFileDialog.getExistingDirectory(self, "Export into folder")
        if folder:
            self.export_to(Path(folder))

    def export_to(self, folder: Path) -> None:
        """Run export_all in a worker with a busy progress dialog."""
        doc = self.state.document
        progress = QProgressDialog("Exporting DXF, STL and report…", "", 0, 0, self)
        progress.setCancelButton(None)
        progress.setWindowModality(Qt.WindowModality.WindowModal)
        progress.setMinimumDuration(300)
        self._export_thread = TaskThread(lambda: workspace.export(doc, folder), "export", self)

        def done(outcome: Outcome) -> None:
            # reset() also stops the dialog's show-after-300-ms timer, so that nothing
            # can show the window-modal progress again once the export is over (on a
            # bare X screen it once stayed up over the error box and blocked it)
            progress.reset()
            progress.close()
            progress.deleteLater()
            if self._export_thread is not None:
                self._export_thread.wait()
                self._export_thread.deleteLater()
                self._export_thread = None
            if outcome.ok:
                flags = list(getattr(outcome.result, "flags", []) or [])
                if flags:
                    text = (f"exported to {folder} with {workspace.flag_summary(flags)} "
                            "(details in Messages)")
                    self.messages.add("warning", "export", text, flags)
                else:
                    text = f"exported to {folder}: no problems flagged"
                    self.messages.add("info", "export", text)
                self.state.status(text, 0)
            else:
                error = workspace.refusal_text(outcome.error)
                self.messages.add("error", "export", f"export to {folder} failed: {error}")
                QMessageBox.critical(self, APP_NAME, f"Export failed:\n{error}")
            self.exportFinished.emit(outcome)

        self._export_thread.done.connect(done)
        self._export_thread.start()

    def save_screenshot(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Save screenshot", "studio.png", "PNG (*.png)")
        if path:
            # what the screen shows (a grab() would render offscreen)
            if screenshot(self, Path(path)):
                self.state.status(f"screenshot saved to {path}")
            else:
                self.state.status(f"cannot write the screenshot {path}")

    # -- closing -------------------------------------------------------------
    def closeEvent(self, event: QCloseEvent) -> None:
        if self.optimize_panel.running:
            answer = QMessageBox.question(
                self, APP_NAME, "An optimization is running. Stop it and close?",
                QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            )
            if answer != QMessageBox.StandardButton.Yes:
                event.ignore()
                return
        if not self.maybe_save():
            event.ignore()
            return
        self.shutdown()
        event.accept()

    def shutdown(self) -> None:
        """Stop every timer and thread and finalize VTK (idempotent)."""
        if self._closing:
            return
        self._closing = True
        # the undo stack outlives the window's C++ half: its destructor clears
        # a dirty stack and emits cleanChanged into a slot of the deleted
        # window (the "Internal C++ object (MainWindow) already deleted" on quit)
        self.undo_stack.blockSignals(True)
        self.throttle.stop()
        self._move_timer.stop()
        self.statusBar().clearMessage()  # stops the status bar's message timer
        self.autosave.stop()
        self.autosave.discard()  # a clean exit leaves no recovery file
        self.surface_panel.stop()
        self.optimize_panel.shutdown()
        self.live.shutdown()
        self._best_worker.shutdown()
        if isinstance(self._live_fn, ProcessLiveSolve):
            self._live_fn.close()
        if self._export_thread is not None:
            self._export_thread.wait()
        if self._profile_thread is not None:
            self._profile_thread.wait()
        self.release_player.shutdown()
        self.view3d.close_view()
        QApplication.processEvents()
