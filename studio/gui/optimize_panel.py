"""The Optimize panel: start, pause, resume and stop an adaptive-GA run.

The run is :func:`studio.optimize.run` with a :class:`RunState`, executed in a
:class:`~studio.gui.workers.TaskThread` that owns the process pool (workers
are spawned, so they start without Qt). The panel only starts the run, pokes
the state and receives one report per generation; the designer keeps working
meanwhile. Reports arrive on the GUI thread through a queued Qt signal.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

from PySide6.QtCharts import QChart, QChartView, QLineSeries, QValueAxis
from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import (
    QCheckBox,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from studio.gui.workers import Outcome, TaskThread
from studio.optimize.settings import AGASettings
from studio.optimize.state import GenerationReport, RunState

#: problem_factory(width_variables) -> a Problem for the current design
ProblemFactory = Callable[[bool], Any]


class _Reporter(QObject):
    """Lives on the GUI thread; its signal is emitted from the run's thread."""

    report = Signal(object)  # GenerationReport


def run_in_processes(run, problem, settings: AGASettings, state: RunState):
    """``run`` with every evaluation in worker processes, never in this process.

    Runs on the optimize thread, which therefore owns the pool. With several
    workers the optimiser's own pool is used (problem sent once, crash
    isolation); with one, the optimiser would evaluate in-process, and a
    Python-heavy thread starves the GUI thread of the GIL, so a one-process
    spawned pool is given as its map instead. Workers are spawned: no Qt.
    """
    if settings.n_workers > 1:
        return run(problem, settings, state)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(
        max_workers=1, mp_context=multiprocessing.get_context(settings.mp_context)
    ) as pool:
        return run(problem, settings, state, map_fn=pool.map)


def format_eta(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "ETA –"
    m, s = divmod(int(round(seconds)), 60)
    return f"ETA {m} min {s:02d} s" if m else f"ETA {s} s"


class OptimizePanel(QWidget):
    """Controls, progress and convergence chart of one background run."""

    generationReported = Signal(object)  # GenerationReport (GUI thread)
    bestImproved = Signal(object)  # GenerationReport whose best is new
    runFinished = Signal(object)  # Outcome (result: RunResult, or error)
    applyBestRequested = Signal(object)  # GenerationReport or RunResult with the best
    runningChanged = Signal(bool)

    def __init__(self, problem_factory: ProblemFactory, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._problem_factory = problem_factory
        self._thread: TaskThread | None = None
        self._state: RunState | None = None
        self._reporter = _Reporter(self)
        self._reporter.report.connect(self._on_report)
        self._best_fitness = math.inf
        self._planned_generations = 1
        self.best: Any = None  # latest GenerationReport or RunResult with the best
        self.result: Any = None
        self._build()
        self._update_buttons()

    # -- widgets -------------------------------------------------------------
    def _build(self) -> None:
        self.population = QSpinBox(minimum=2, maximum=1000, value=50)
        self.generations = QSpinBox(minimum=0, maximum=10000, value=50)
        self.seed = QSpinBox(minimum=0, maximum=2**31 - 1, value=1)
        self.workers = QSpinBox(minimum=1, maximum=256, value=max(1, os.cpu_count() or 1))
        self.width_variables = QCheckBox("width variables w̄1, w̄2")
        self.refine = QCheckBox("refine the best locally")
        form = QFormLayout()
        form.addRow("Population", self.population)
        form.addRow("Generations", self.generations)
        form.addRow("Seed", self.seed)
        form.addRow("Worker processes", self.workers)
        form.addRow(self.width_variables)
        form.addRow(self.refine)

        self.start_button = QPushButton("Start")
        self.pause_button = QPushButton("Pause")
        self.resume_button = QPushButton("Resume")
        self.stop_button = QPushButton("Stop")
        self.apply_button = QPushButton("Apply best")
        self.apply_button.setToolTip("Put the best design so far into the editable design")
        self.start_button.clicked.connect(self.start)
        self.pause_button.clicked.connect(self.pause)
        self.resume_button.clicked.connect(self.resume)
        self.stop_button.clicked.connect(self.stop)
        self.apply_button.clicked.connect(self._apply_best)
        buttons = QGridLayout()
        buttons.addWidget(self.start_button, 0, 0)
        buttons.addWidget(self.pause_button, 0, 1)
        buttons.addWidget(self.resume_button, 0, 2)
        buttons.addWidget(self.stop_button, 0, 3)

        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.eta_label = QLabel("ETA –")
        row = QHBoxLayout()
        row.addWidget(self.progress, 1)
        row.addWidget(self.eta_label)
        self.best_label = QLabel("best δ̄ –")
        self.best_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        self.best_series = QLineSeries(name="best δ̄ (%)")
        self.mean_series = QLineSeries(name="mean δ̄ (%)")
        chart = QChart()
        chart.addSeries(self.best_series)
        chart.addSeries(self.mean_series)
        self.x_axis = QValueAxis(titleText="generation", labelFormat="%d")
        self.y_axis = QValueAxis(titleText="δ̄ (%)")
        chart.addAxis(self.x_axis, Qt.AlignmentFlag.AlignBottom)
        chart.addAxis(self.y_axis, Qt.AlignmentFlag.AlignLeft)
        for s in (self.best_series, self.mean_series):
            s.attachAxis(self.x_axis)
            s.attachAxis(self.y_axis)
        chart.legend().setAlignment(Qt.AlignmentFlag.AlignBottom)
        chart.setMargins(chart.margins() * 0)
        self.generations.valueChanged.connect(self._planned_axis)
        self._planned_axis(self.generations.value())
        self.chart_view = QChartView(chart)
        self.chart_view.setRenderHint(QPainter.RenderHint.Antialiasing)
        self.chart_view.setMinimumHeight(180)

        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addLayout(buttons)
        layout.addLayout(row)
        layout.addWidget(self.best_label)
        layout.addWidget(self.chart_view, 1)
        layout.addWidget(self.apply_button)

    # -- run control ---------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread is not None

    def settings(self) -> AGASettings:
        return AGASettings(
            population=self.population.value(),
            generations=self.generations.value(),
            seed=self.seed.value(),
            workers=self.workers.value(),
            refine=self.refine.isChecked(),
        )

    def start(self) -> None:
        """Build the problem from the current design and run it in the background."""
        if self.running:
            return
        from studio.optimize import aga

        problem = self._problem_factory(self.width_variables.isChecked())
        settings = self.settings()
        state = RunState(on_report=self._reporter.report.emit)
        self._state = state
        self._best_fitness = math.inf
        self._planned_generations = settings.generations
        self.best = None
        self.result = None
        self.best_series.clear()
        self.mean_series.clear()
        self.progress.setValue(0)
        self.eta_label.setText("ETA –")
        self.best_label.setText("best δ̄ –")
        self._thread = TaskThread(
            lambda: run_in_processes(aga.run, problem, settings, state), name="optimize",
            parent=self,
        )
        self._thread.done.connect(self._on_done)
        self._thread.start()
        self._update_buttons()
        self.runningChanged.emit(True)

    def pause(self) -> None:
        if self._state is not None:
            self._state.request_pause()
            self._update_buttons()

    def resume(self) -> None:
        if self._state is not None:
            self._state.resume()
            self._update_buttons()

    def stop(self) -> None:
        """Ask the run to stop after the current chunk of evaluations."""
        if self._state is not None:
            self._state.request_cancel()
            self.stop_button.setEnabled(False)

    def shutdown(self) -> None:
        """Cancel a run and wait for its thread (window closing)."""
        if self._thread is not None:
            self.stop()
            self._thread.wait()
            self._finish()

    # -- reports -------------------------------------------------------------
    def _on_report(self, report: GenerationReport) -> None:
        best = 100.0 * report.best_fitness
        self.best_series.append(report.generation, best)
        if math.isfinite(report.mean_fitness):
            self.mean_series.append(report.generation, 100.0 * report.mean_fitness)
        self._rescale()
        self.progress.setValue(int(round(100 * report.progress)))
        self.eta_label.setText(format_eta(report.eta))
        self.best_label.setText(
            f"gen {report.generation}/{report.generations}: best δ̄ {best:.2f} %, "
            f"{report.evaluations} evaluations, {report.failures} failed, "
            f"{report.wall_time:.0f} s"
        )
        self.generationReported.emit(report)
        if report.best_fitness < self._best_fitness:
            self._best_fitness = report.best_fitness
            self.best = report
            self.bestImproved.emit(report)
        self._update_buttons()

    def _planned_axis(self, generations: int) -> None:
        """Before a run: the x axis spans the planned generations, integer ticks."""
        if self.running:
            return
        span = max(1, int(generations))
        self.x_axis.setRange(0, span)
        self.x_axis.setTickCount(min(span, 10) + 1)

    def _rescale(self) -> None:
        ys = [p.y() for s in (self.best_series, self.mean_series) for p in s.points()]
        xs = [p.x() for p in self.best_series.points()]
        if not ys:
            return
        span = max(1, int(max(xs)), self._planned_generations)
        self.x_axis.setRange(0, span)
        self.x_axis.setTickCount(min(span, 10) + 1)
        top = max(ys)
        self.y_axis.setRange(0.0, top * 1.1 if top > 0 else 1.0)

    def _on_done(self, outcome: Outcome) -> None:
        if outcome.ok:
            self.result = outcome.result
            if outcome.result.best_evaluation.ok:
                self.best = outcome.result
            self.progress.setValue(100 if not outcome.result.cancelled else self.progress.value())
            self.eta_label.setText("stopped" if outcome.result.cancelled else "done")
        else:
            self.eta_label.setText("failed")
            self.best_label.setText(f"run failed: {outcome.error}")
        self._finish()
        self.runFinished.emit(outcome)

    def _finish(self) -> None:
        if self._thread is not None:
            self._thread.wait()
            self._thread.deleteLater()
        self._thread = None
        self._state = None
        self._update_buttons()
        self.runningChanged.emit(False)

    def _apply_best(self) -> None:
        if self.best is not None:
            self.applyBestRequested.emit(self.best)

    def _update_buttons(self) -> None:
        running = self.running
        paused = running and self._state is not None and self._state.paused()
        self.start_button.setEnabled(not running)
        self.pause_button.setEnabled(running and not paused)
        self.resume_button.setEnabled(paused)
        self.stop_button.setEnabled(running)
        self.apply_button.setEnabled(self.best is not None)
        for w in (self.population, self.generations, self.seed, self.workers,
                  self.width_variables, self.refine):
            w.setEnabled(not running)
