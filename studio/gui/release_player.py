"""Watch the assembly happen: a release-fraction slider and Play/Pause under the 3D view.

"Release path" computes the design's converged states from flat (0) to
assembled (1) (:func:`studio.assembly.path_states.release_path`) in a
:class:`~studio.gui.workers.TaskThread` behind a progress dialog that can
cancel it (the solver polls the cancel flag once per step). The states come
back by signal; everything drawn is drawn here, on the GUI thread, through
the 3D view's public ``set_ribbons`` (the colour goes in its per-node value:
strain % or height above the substrate mm, on one scale for the whole path).
The slider's ticks mark the flagged fractions (orange: a section below the
substrate, red: two ribbons touching) and the flags are listed in Messages.
"Export…" writes the animation as GIF or MP4 (studio.export.animation,
rendered off-screen frame by frame on this thread between events, with a
progress dialog that can cancel). A new design on screen drops the path.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QRect, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QPainter, QPen
from PySide6.QtWidgets import (
    QApplication,
    QComboBox,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QProgressDialog,
    QPushButton,
    QSlider,
    QStyle,
    QStyleOptionSlider,
    QWidget,
)

from studio.gui.workers import Outcome, TaskThread
from studio.workspace.model import RibbonDraw

STEPS = 1000  # slider positions from 0 to 1
PLAY_MS = 40  # Play asks for a frame every 40 ms ...
PLAY_SECONDS = 4.0  # ... and runs through the whole path in 4 s
DIP_COLOUR = "#e08000"
CONTACT_COLOUR = "#d01010"
#: the 3D view's colour bar (its name is the array it colours by)
BAR_NAME = "U1 (mm)"


class FlagSlider(QSlider):
    """A horizontal 0..STEPS slider that marks flagged fractions with ticks."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(Qt.Orientation.Horizontal, parent)
        self.setRange(0, STEPS)
        self.setObjectName("release-slider")
        self.flags: list[tuple[float, str]] = []  # (fraction, colour)
        self.setMinimumHeight(26)
        self.setMinimumWidth(260)  # the buttons beside it must not squeeze the scrubbing room

    def set_flags(self, flags: list[tuple[float, str]]) -> None:
        self.flags = list(flags)
        self.update()

    def tick_x(self, fraction: float) -> int:
        """The x pixel of a fraction on the groove (for the ticks and tests)."""
        opt = QStyleOptionSlider()
        self.initStyleOption(opt)
        groove = self.style().subControlRect(QStyle.ComplexControl.CC_Slider, opt,
                                             QStyle.SubControl.SC_SliderGroove, self)
        handle = self.style().subControlRect(QStyle.ComplexControl.CC_Slider, opt,
                                             QStyle.SubControl.SC_SliderHandle, self)
        span = groove.width() - handle.width()
        return groove.x() + handle.width() // 2 + round(fraction * span)

    def paintEvent(self, event) -> None:
        super().paintEvent(event)
        if not self.flags:
            return
        p = QPainter(self)
        for f, colour in self.flags:
            p.setPen(QPen(QColor(colour), 2))
            x = self.tick_x(f)
            p.drawLine(x, self.height() - 7, x, self.height() - 1)
            p.drawLine(x, 0, x, 5)
        p.end()


class _Relay(QObject):
    """Progress from the worker thread, queued to the GUI thread."""

    progressed = Signal(float, str)


class ReleasePlayer(QWidget):
    """The slider, Play/Pause, colour choice and export of the release path."""

    computed = Signal(object)  # Outcome of a computation (tests)
    frameShown = Signal(float)  # the fraction just drawn

    def __init__(self, view, document: Callable[[], Any], messages=None,
                 redraw: Callable[[], None] | None = None,
                 status: Callable[[str], None] | None = None,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("release-player")
        self.view = view
        self._document = document
        self._messages = messages
        self._redraw = redraw
        self._status = status or (lambda _text: None)
        self.path = None  # the ReleasePath on the slider
        self._doc = None  # the document it belongs to
        self._thread: TaskThread | None = None
        self._cancel = threading.Event()
        self.progress: QProgressDialog | None = None
        self._showing = False  # the view shows a state of the path
        self.compute_button = QPushButton("Release path")
        self.compute_button.setToolTip("solve the release path from flat (0) to assembled (1) "
                                       "and keep its states, to scrub and play")
        self.compute_button.clicked.connect(self.compute)
        self.play_button = QPushButton("Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._play_toggled)
        self.slider = FlagSlider()
        self.slider.setToolTip("release fraction: 0 the flat precursor, 1 assembled; ticks "
                               "mark flags (orange: below the substrate, red: ribbons touch)")
        self.slider.valueChanged.connect(self._slider_moved)
        self.label = QLabel("release —")
        self.label.setMinimumWidth(90)
        self.colour = QComboBox()
        self.colour.addItems(["strain (%)", "height (mm)"])
        self.colour.setToolTip("colour the ribbons by the fibre strain or by the height of "
                               "each section's lowest point above the substrate")
        self.colour.currentIndexChanged.connect(lambda _: self._redraw_frame())
        self.export_button = QPushButton("Export…")
        self.export_button.setToolTip("write the release as a GIF or MP4 animation")
        self.export_button.clicked.connect(lambda: self.export_animation())
        self.back_button = QPushButton("Assembled")
        self.back_button.setToolTip("back to the assembled design as the live solve draws it")
        self.back_button.clicked.connect(self.show_assembled)
        self.flags_label = QLabel("")
        self.flags_label.setObjectName("release-flags")
        row = QHBoxLayout(self)
        row.setContentsMargins(4, 2, 4, 2)
        for w in (self.compute_button, self.play_button):
            row.addWidget(w)
        row.addWidget(self.slider, 1)
        for w in (self.label, self.colour, self.export_button, self.back_button,
                  self.flags_label):
            row.addWidget(w)
        self._play_from = (0.0, 0.0)  # (clock s, fraction) where Play started
        self.timer = QTimer(self, objectName="release-play")
        self.timer.setInterval(PLAY_MS)
        self.timer.timeout.connect(self._tick)
        self._relay = _Relay(self)
        self._relay.progressed.connect(self._progressed)
        self._enable(False)

    # -- state ---------------------------------------------------------------
    def _enable(self, on: bool) -> None:
        for w in (self.play_button, self.slider, self.colour, self.export_button,
                  self.back_button):
            w.setEnabled(on)

    @property
    def colour_by(self) -> str:
        return "height" if self.colour.currentIndex() == 1 else "strain"

    @property
    def fraction(self) -> float:
        return self.slider.value() / STEPS

    def document_changed(self, doc: Any) -> None:
        """Another design on screen: its path is not this one."""
        if self.path is not None and doc is not self._doc:
            self.drop()

    def drop(self) -> None:
        """Forget the path (the view goes back to the live drawing)."""
        self.play_button.setChecked(False)
        self.path = None
        self._doc = None
        self.slider.set_flags([])
        self.flags_label.setText("")
        self.label.setText("release —")
        self._enable(False)
        self._restore_bar()

    # -- computation -----------------------------------------------------------
    def compute(self) -> None:
        """Solve the release path of the design on screen, in a worker thread."""
        from studio.assembly.path_states import release_path

        doc = self._document()
        if doc is None or self._thread is not None:
            return
        self._cancel.clear()
        relay = self._relay
        cancel = self._cancel

        def job():
            return release_path(doc, progress=lambda f, what: relay.progressed.emit(f, what),
                                cancel=cancel.is_set)

        progress = QProgressDialog("Solving the release path…", "Cancel", 0, 100, self)
        progress.setWindowModality(Qt.WindowModality.WindowModal)
        progress.setMinimumDuration(300)
        progress.canceled.connect(cancel.set)
        self.progress = progress
        self._thread = thread = TaskThread(job, "release-path", self)

        def done(outcome: Outcome) -> None:
            cancelled = cancel.is_set()  # before close(): closing the dialog emits canceled
            progress.canceled.disconnect(cancel.set)
            progress.reset()
            progress.close()
            progress.deleteLater()
            self.progress = None
            thread.wait()
            thread.deleteLater()
            self._thread = None
            self._finished(doc, outcome, cancelled)
            self.computed.emit(outcome)

        thread.done.connect(done)
        thread.start()

    def _progressed(self, fraction: float, what: str) -> None:
        dialog = self.progress
        if dialog is not None:
            if dialog.wasCanceled():  # cancel() and Esc reach here, not only the button
                self._cancel.set()
            dialog.setLabelText(f"Release path: {what}…")
            # below 100: at its maximum the dialog resets and closes itself, before
            # the result is in; a modal dialog's setValue also runs queued events
            dialog.setValue(min(99, round(100 * fraction)))

    def _finished(self, doc: Any, outcome: Outcome, cancelled: bool) -> None:
        if cancelled:
            self._status("release path cancelled")
            return
        if not outcome.ok:
            text = f"release path failed: {outcome.error.splitlines()[-1]}"
            self._status(text)
            if self._messages is not None:
                self._messages.add("error", "release path", text)
            return
        if self._document() is not doc:
            self._status("the design changed while its release path was solved: not shown")
            return
        self.show_path(outcome.result, doc)

    def show_path(self, path, doc: Any) -> None:
        """Put a computed ReleasePath of ``doc`` on the slider and draw its end."""
        self.path = path
        self._doc = doc
        flags = [(float(f), DIP_COLOUR) for f in path.dip_fractions]
        flags += [(float(f), CONTACT_COLOUR) for f in path.contact_fractions]
        self.slider.set_flags(flags)
        self._enable(True)
        self._log(path)
        self.slider.blockSignals(True)
        self.slider.setValue(STEPS)
        self.slider.blockSignals(False)
        self.show_fraction(1.0)

    def _log(self, path) -> None:
        from studio.export.animation import flag_text

        dips, contacts = path.dip_fractions, path.contact_fractions
        summary = (f"release path: {path.n_states} states ({path.solves} solves, interpolated "
                   f"within {path.interp_tol:.3g} mm); ")
        if not len(dips) and not len(contacts):
            summary += "no section below the substrate, no ribbons touching"
        else:
            summary += (f"below the substrate at {len(dips)} fractions, ribbons touching at "
                        f"{len(contacts)}")
        self.flags_label.setText("" if not (len(dips) or len(contacts)) else
                                 f"⚑ {len(dips)} below, {len(contacts)} touching")
        self._status(summary)
        if self._messages is None:
            return
        details = [f"{float(path.fractions[j]):.4g}: {flag_text(path, j)}"
                   for j in range(path.n_states) if flag_text(path, j)]
        self._messages.add("warning" if details else "info", "release path", summary, details)

    # -- drawing ---------------------------------------------------------------
    def _slider_moved(self, value: int) -> None:
        if self.path is not None:
            self.show_fraction(value / STEPS)

    def _redraw_frame(self) -> None:
        if self.path is not None and self._showing:
            self.show_fraction(self.fraction)

    def show_fraction(self, fraction: float) -> None:
        """Draw the design at a release fraction (GUI thread)."""
        from studio.export.animation import colour_range, flag_text, node_values

        path = self.path
        if path is None:
            return
        if self._document() is not self._doc:
            # the design on screen changed without a drawn result (one that
            # could not be built): this path is not of it
            self.drop()
            return
        st = path.at(fraction)
        values = node_values(st, self.colour_by)
        draws = [RibbonDraw(points=p, e2=T[:, :, 1], width=w, u1=v)
                 for p, T, w, v in zip(st.points, st.triads, path.width, values, strict=True)]
        self.view.set_ribbons(draws, (), render=False)
        lo, hi = colour_range(path, self.colour_by)
        bars = self.view.plotter.scalar_bars
        if BAR_NAME in bars:
            # one scale and title for the whole path (the view's own are U1's)
            bars[BAR_NAME].SetTitle("strain (%)" if self.colour_by == "strain" else "height (mm)")
            bars[BAR_NAME].SetLabelFormat("%.2f")  # strains of tenths of a percent
            # by name: unnamed, pyvista sets the range of the last mapper added
            # (the wedges', the thin layer's), not the ribbons'
            self.view.plotter.update_scalar_bar_range((lo, hi), name=BAR_NAME)
        self.view.render()
        self._showing = True
        flags = flag_text(path, st.nearest)
        self.label.setText(f"release {fraction:.3f}")
        self.label.setToolTip(flags or "no flag at the nearest kept state")
        self.frameShown.emit(float(fraction))

    def _restore_bar(self) -> None:
        if not self._showing:
            return
        self._showing = False
        bars = self.view.plotter.scalar_bars
        if BAR_NAME in bars:
            bars[BAR_NAME].SetTitle(BAR_NAME)
            bars[BAR_NAME].SetLabelFormat("%.1f")  # the view's own
        if self._redraw is not None:
            self._redraw()

    def show_assembled(self) -> None:
        """Back to the live drawing of the assembled design (wedges, U1)."""
        self.play_button.setChecked(False)
        self._restore_bar()

    # -- play ------------------------------------------------------------------
    def _play_toggled(self, on: bool) -> None:
        self.play_button.setText("Pause" if on else "Play")
        if on:
            if self.slider.value() >= STEPS:
                self.slider.setValue(0)
            # by the clock, not by frames: in software GL a frame of the window
            # costs 50-300 ms, so Play drops frames rather than slowing down
            self._play_from = (time.monotonic(), self.fraction)
            self.timer.start()
        else:
            self.timer.stop()

    def _tick(self) -> None:
        t0, f0 = self._play_from
        f = min(1.0, f0 + (time.monotonic() - t0) / PLAY_SECONDS)
        v = max(self.slider.value() + 1, round(f * STEPS))
        self.slider.setValue(min(STEPS, v))
        if v >= STEPS:
            self.play_button.setChecked(False)

    # -- export ----------------------------------------------------------------
    def export_animation(self, target: str | Path | None = None, frames: int | None = None) -> int:
        """Write the release as GIF or MP4 (asks where when ``target`` is None);
        the frames written (0: cancelled or refused, the reason in the status)."""
        from studio.export.animation import FRAMES, write_animation
        from studio.geometry.errors import StudioInputError

        if self.path is None:
            return 0
        if target is None:
            name, _ = QFileDialog.getSaveFileName(self, "Export the release animation",
                                                  "release.gif", "Animation (*.gif *.mp4)")
            if not name:
                return 0
            target = name
        n = FRAMES if frames is None else int(frames)
        progress = QProgressDialog("Rendering the release animation…", "Cancel", 0, n, self)
        progress.setWindowModality(Qt.WindowModality.WindowModal)
        progress.setMinimumDuration(300)

        def on_frame(done: int, total: int) -> bool:  # noqa: ARG001 - the writer's callback
            progress.setValue(done)
            QApplication.processEvents()  # the dialog's Cancel, and the window, stay alive
            return not progress.wasCanceled()

        try:
            count = write_animation(self.path, target, frames=n, colour=self.colour_by,
                                    on_frame=on_frame)
        except StudioInputError as exc:
            self._status(f"animation refused: {exc}")
            return 0
        finally:
            progress.reset()
            progress.close()
            progress.deleteLater()
        self._status(f"animation: {count} frames written to {target}" if count else
                     "animation cancelled")
        if count and self._messages is not None:
            self._messages.add("info", "release path", f"animation: {count} frames written to "
                               f"{target}")
        return count

    def shutdown(self) -> None:
        """Stop playing and any computation (the window closes)."""
        self.timer.stop()
        self._cancel.set()
        if self._thread is not None:
            self._thread.wait()


def tick_rect(slider: FlagSlider, fraction: float) -> QRect:
    """The rectangle a flag's tick is painted in (tests read the screen there)."""
    x = slider.tick_x(fraction)
    return QRect(x - 1, 0, 3, slider.height())


__all__ = ["FlagSlider", "ReleasePlayer", "tick_rect"]
