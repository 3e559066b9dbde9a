"""The Optimize panel: start, pause, resume and stop an adaptive-GA run.

The run is :func:`studio.optimize.run` with a :class:`RunState`, executed in a
:class:`~studio.gui.workers.TaskThread` that owns the process pool (workers
are spawned, so they start without Qt). The panel only starts the run, pokes
the state and receives one report per generation; the designer keeps working
meanwhile. Reports arrive on the GUI thread through a queued Qt signal.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections import Counter
from collections.abc import Callable
from typing import Any

from PySide6.QtCharts import QChart, QChartView, QLineSeries, QValueAxis
from PySide6.QtCore import QObject, QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QProgressBar,
    QPushButton,
    QSizePolicy,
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
    """Lives on the GUI thread; its signals are emitted from the run's thread."""

    report = Signal(object)  # GenerationReport
    failure = Signal(str)  # why one evaluation failed


#: the optimiser logs each failed evaluation here, at INFO, with its reason
AGA_LOGGER = "studio.optimize.aga"
FAILED_EVALUATION = "evaluation failed at %s: %s"


class _FailureHandler(logging.Handler):
    """Picks the optimiser's failed-evaluation records out of its log (any thread)."""

    def __init__(self, reporter: _Reporter) -> None:
        super().__init__(logging.INFO)
        self._reporter = reporter

    def emit(self, record: logging.LogRecord) -> None:
        if record.msg == FAILED_EVALUATION and len(record.args or ()) == 2:
            self._reporter.failure.emit(str(record.args[1]))


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def group_failures(reasons: dict[str, int]) -> list[str]:
    """'12 × reason' lines by kind of reason, the most frequent first.

    Messages that differ only in their numbers (where a ribbon folds, by how
    much) are one reason: the numbers become '…' and the first message is
    quoted as an example.
    """
    groups: dict[str, list] = {}
    for why, n in reasons.items():
        key = _NUMBER.sub("…", why)
        group = groups.setdefault(key, [0, why, 0])
        group[0] += n
        group[2] += 1
    lines = []
    for key, (n, example, variants) in sorted(groups.items(), key=lambda kv: -kv[1][0]):
        lines.append(f"{n} × {key}" + (f" (e.g. {example})" if variants > 1 else ""))
    return lines


#: tooltips of the run's settings: meaning and units
TIPS = {
    "population": "designs per generation of the genetic algorithm; more explores better "
                  "and costs proportionally more evaluations",
    "generations": "generations after the initial population; 0 evaluates the initial "
                   "population only",
    "seed": "random seed: the same seed, settings and design repeat the same run",
    "workers": "worker processes evaluating designs in parallel (the machine's cores)",
    "width": "also optimise the ribbon widths besides the sample points: w̄1, w̄2 of "
             "eq. 16 (fractions of the widest width; per ribbon on a caged framework), "
             "or the k controls of the design's width profile when it has one",
    "refine": "after the last generation, refine the best design by a local search",
    "method": "the paper's adaptive genetic algorithm, or CMA-ES, which keeps improving "
              "where the GA's population collapses on a framework's 24-60 variables "
              "(docs/optimizer.md)",
    "scheduler": "where the designs are evaluated: empty for this machine's worker "
                 "processes, or a running Dask scheduler (tcp://HOST:8786) whose cluster "
                 "evaluates them; the same seed gives the same result either way "
                 "(docs/cluster.md). Kept in the studio's settings",
    "from_design": "the current design is one of the first generation, so the run never "
                   "ends worse than it",
}


def run_in_processes(run, problem, settings: AGASettings, state: RunState):
    """``run`` with every evaluation in worker processes, never in this process.

    Runs on the optimize thread, which therefore owns the pool. With several
    workers the optimiser's own pool is used (problem sent once, crash
    isolation); with one, the optimiser would evaluate in-process, and a
    Python-heavy thread starves the GUI thread of the GIL, so a one-process
    spawned pool is given as its map instead. Workers are spawned: no Qt.
    """
    if settings.n_workers > 1 or settings.scheduler is not None:
        return run(problem, settings, state)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from studio.lifeline import die_with_parent

    with ProcessPoolExecutor(
        max_workers=1, mp_context=multiprocessing.get_context(settings.mp_context),
        initializer=die_with_parent,  # a killed studio must not leave its worker running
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
    failuresExplained = Signal(str, list)  # "16 of 300 evaluations failed", reason lines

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
        self.population.setSuffix(" designs")
        self.workers.setSuffix(" processes")
        # "1 processes" read as a typo on screen
        self.workers.valueChanged.connect(
            lambda n: self.workers.setSuffix(" process" if n == 1 else " processes"))
        self.workers.setSuffix(" process" if self.workers.value() == 1 else " processes")
        self.width_variables = QCheckBox("width variables")
        self.refine = QCheckBox("refine the best locally")
        self.method = QComboBox()
        self.method.addItem("adaptive GA (paper)", "aga")
        self.method.addItem("CMA-ES", "cmaes")
        self.from_design = QCheckBox("start from the current design")
        self.scheduler = QLineEdit()
        self.scheduler.setObjectName("optimize.scheduler")
        self.scheduler.setPlaceholderText("this machine (or tcp://HOST:8786)")
        self.scheduler.setClearButtonEnabled(True)
        self._scheduler_restored = False
        self.scheduler.textChanged.connect(lambda _: self._update_buttons())
        form = QFormLayout()
        for label, box, tip in (("Method", self.method, "method"),
                                ("Population", self.population, "population"),
                                ("Generations", self.generations, "generations"),
                                ("Seed", self.seed, "seed"),
                                ("Workers", self.workers, "workers"),
                                ("Run on", self.scheduler, "scheduler")):
            box.setToolTip(TIPS[tip])
            name = QLabel(label)
            name.setToolTip(TIPS[tip])
            form.addRow(name, box)
        self.width_variables.setToolTip(TIPS["width"])
        self.refine.setToolTip(TIPS["refine"])
        self.from_design.setToolTip(TIPS["from_design"])
        form.addRow(self.width_variables)
        form.addRow(self.from_design)
        form.addRow(self.refine)

        self.start_button = QPushButton("Start")
        self.start_button.setToolTip("Optimise the current design's sample points in the "
                                     "background; you can keep editing")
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
        self.progress.setToolTip("generations done of those planned")
        self.eta_label = QLabel("ETA –")
        self.eta_label.setToolTip("estimated time to the last generation, from the "
                                  "generations so far; frozen while paused")
        row = QHBoxLayout()
        row.addWidget(self.progress, 1)
        row.addWidget(self.eta_label)
        self.activity = QLabel("")
        self.activity.setObjectName("optimize.activity")
        self.activity.setWordWrap(True)
        self.activity.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.best_label = QLabel("best δ̄ –")
        self.best_label.setWordWrap(True)
        self.best_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.best_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.failure_reasons: Counter[str] = Counter()
        self._reporter.failure.connect(self._on_failure)
        self._failure_handler = _FailureHandler(self._reporter)
        self._paused_shown = False
        self._busy_before_pause = False
        # a pause takes effect only when the evaluations under way are done: poll
        # the run's "holding" flag so the panel says "paused" only once it is true
        self._hold_poll = QTimer(self, interval=100)
        self._hold_poll.timeout.connect(self._show_pause)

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
        self.y_axis.setLabelFormat("%.3g")  # short tick labels: never elided to "…"
        self.x_axis.setTitleVisible(True)
        self.generations.valueChanged.connect(self._planned_axis)
        self._planned_axis(self.generations.value())
        self.chart_view = QChartView(chart)
        self.chart_view.setRenderHint(QPainter.RenderHint.Antialiasing)
        self.chart_view.setMinimumHeight(200)
        self.chart_view.setMinimumWidth(220)
        self.chart_view.setToolTip("best and mean δ̄ (%) of each generation")

        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addLayout(buttons)
        layout.addLayout(row)
        layout.addWidget(self.activity)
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
            method=self.method.currentData(),
            seed_start=self.from_design.isChecked(),
            scheduler=self.scheduler.text().strip() or None,
        )

    def start(self) -> None:
        """Build the problem from the current design and run it in the background."""
        if self.running:
            return
        from studio.optimize import aga

        try:
            settings = self.settings()
        except ValueError as exc:  # a mistyped scheduler address: say so, start nothing
            self.activity.setText(f"Run on: {exc}")
            return
        self._remember_scheduler(settings.scheduler)
        if settings.scheduler is not None:
            from studio.optimize.cluster import quiet_dask_logs

            quiet_dask_logs()  # the panel says what happened, in one line
        problem = self._problem_factory(self.width_variables.isChecked())
        state = RunState(on_report=self._reporter.report.emit)
        self._state = state
        self._best_fitness = math.inf
        self._planned_generations = settings.generations
        self.best = None
        self.result = None
        self.best_series.clear()
        self.mean_series.clear()
        # a new run starts on its own scale, not the last run's
        self._planned_axis(settings.generations, force=True)
        self.y_axis.setRange(0.0, 1.0)
        self.failure_reasons = Counter()
        self._paused_shown = False
        logger = logging.getLogger(AGA_LOGGER)
        self._logger_level = logger.level
        if logger.getEffectiveLevel() > logging.INFO:
            logger.setLevel(logging.INFO)  # the failed evaluations' reasons are INFO records
        logger.addHandler(self._failure_handler)
        # there is no per-evaluation progress: until generation 0 is reported the
        # bar is busy and the text says what the run is doing
        self.progress.setRange(0, 0)
        self.eta_label.setText("ETA –")
        where = (f"the Dask cluster at {settings.scheduler}" if settings.scheduler else
                 f"{settings.workers} worker process{'es' if settings.workers != 1 else ''}")
        self.activity.setText(f"evaluating the initial population: {settings.population} "
                              f"designs on {where}…")
        self.best_label.setText("best δ̄ –")
        self.best_label.setToolTip("")
        self._thread = TaskThread(
            lambda: run_in_processes(aga.run, problem, settings, state), name="optimize",
            parent=self,
        )
        self._thread.done.connect(self._on_done)
        self._thread.start()
        self._update_buttons()
        self.runningChanged.emit(True)

    def _app_settings(self) -> QSettings | None:
        """The studio's settings (the main window's QSettings), if the panel is in one."""
        settings = getattr(self.window(), "settings", None)
        return settings if isinstance(settings, QSettings) else None

    def _remember_scheduler(self, address: str | None) -> None:
        settings = self._app_settings()
        if settings is not None:
            settings.setValue("optimize/scheduler", address or "")

    def showEvent(self, event) -> None:
        # the window's settings are reachable only once the panel is in it
        if not self._scheduler_restored:
            self._scheduler_restored = True
            settings = self._app_settings()
            if settings is not None and not self.scheduler.text():
                self.scheduler.setText(str(settings.value("optimize/scheduler", "") or ""))
        super().showEvent(event)

    def pause(self) -> None:
        """Hold the run after the current chunk of evaluations; the ETA stops."""
        if self._state is not None:
            self._state.request_pause()
            self._paused_shown = True
            self._eta_before_pause = self.eta_label.text()
            self.eta_label.setText("pausing…")
            self.activity.setText("pause requested: the run holds when the evaluations "
                                  "under way are done")
            self._hold_poll.start()
            self._show_pause()
            self._update_buttons()

    def _show_pause(self) -> None:
        """Say "paused" only while the run is really held (RunState.holding)."""
        state = self._state
        if state is None or not self._paused_shown:
            self._hold_poll.stop()
            return
        holding = getattr(state, "holding", None)
        if holding is not None and holding.is_set():
            self.eta_label.setText("paused")
            self.activity.setText("paused: no evaluations run until Resume")
            if self.progress.maximum() == 0:
                # the busy bar's animation says "working": held, it stands still
                self.progress.setRange(0, 100)
                self.progress.setValue(0)
                self._busy_before_pause = True

    def resume(self) -> None:
        if self._state is not None:
            self._state.resume()
            self._paused_shown = False
            self._hold_poll.stop()
            self.eta_label.setText(getattr(self, "_eta_before_pause", "ETA –"))
            self.activity.setText("resumed")
            if self._busy_before_pause and self.best_series.count() == 0:
                self.progress.setRange(0, 0)  # still no generation reported: busy again
            self._busy_before_pause = False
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
        self.progress.setRange(0, 100)
        self.progress.setValue(int(round(100 * report.progress)))
        if self._paused_shown:  # paused: the estimate waits for the run to resume
            self._eta_before_pause = format_eta(report.eta)
            holding = getattr(self._state, "holding", None)
            if holding is None or not holding.is_set():
                # the run has not reached a hold yet: a generation of already
                # evaluated (cached) designs or the chunk under way still ends
                self.activity.setText(
                    f"pause requested: generation {report.generation} finished meanwhile; "
                    "the run holds before its next evaluations")
        else:
            self.eta_label.setText(format_eta(report.eta))
            nxt = report.generation + 1
            self.activity.setText(f"evaluating generation {nxt}…" if nxt <= report.generations
                                  else "finishing…")
        failed = f"{report.failures} failed" + (" (reasons in the tooltip and Messages)"
                                                if report.failures else "")
        self.best_label.setText(
            f"gen {report.generation}/{report.generations}: best δ̄ {best:.2f} %, "
            f"{report.evaluations} evaluations, {failed}, {report.wall_time:.0f} s"
        )
        self._failure_tooltip()
        self.generationReported.emit(report)
        if report.best_fitness < self._best_fitness:
            self._best_fitness = report.best_fitness
            self.best = report
            self.bestImproved.emit(report)
        self._update_buttons()

    def _on_failure(self, reason: str) -> None:
        self.failure_reasons[reason] += 1
        self._failure_tooltip()

    def _failure_tooltip(self) -> None:
        if self.failure_reasons:
            self.best_label.setToolTip("failed evaluations by reason:\n"
                                       + "\n".join(group_failures(self.failure_reasons)))

    def _planned_axis(self, generations: int, force: bool = False) -> None:
        """Before a run: the x axis spans the planned generations, integer ticks."""
        if self.running and not force:
            return
        span = max(1, int(generations))
        self.x_axis.setRange(0, span)
        self._x_ticks(span)

    def _x_ticks(self, span: int) -> None:
        """Ticks on whole generations, at most one per label's width: a tick count
        put them at 5.6, 11.1, … labelled "5", "11" (and too many elided the
        labels to "…" in a narrow dock)."""
        label_px = self.fontMetrics().horizontalAdvance(str(span)) + 14
        room = max(2, (self.chart_view.width() - 60) // label_px) if hasattr(
            self, "chart_view") else 10
        room = min(room, 10)
        step = next(m * 10 ** e for e in range(0, 8) for m in (1, 2, 5)
                    if m * 10 ** e * room >= span)
        self.x_axis.setTickType(QValueAxis.TickType.TicksDynamic)
        self.x_axis.setTickAnchor(0.0)
        self.x_axis.setTickInterval(float(step))

    def _rescale(self) -> None:
        ys = [p.y() for s in (self.best_series, self.mean_series) for p in s.points()]
        xs = [p.x() for p in self.best_series.points()]
        if not ys:
            return
        span = max(1, int(max(xs)), self._planned_generations)
        self.x_axis.setRange(0, span)
        self._x_ticks(span)
        top, low = max(ys), min(ys)
        pad = 0.1 * (top - low) if top > low else 0.1 * abs(top) or 1.0
        self.y_axis.setRange(max(0.0, low - pad), top + pad)

    def _on_done(self, outcome: Outcome) -> None:
        self.progress.setRange(0, 100)
        self._paused_shown = False
        self._hold_poll.stop()
        if outcome.ok:
            r = outcome.result
            self.result = r
            if r.best_evaluation.ok:
                self.best = r
            self.progress.setValue(100 if not r.cancelled else self.progress.value())
            self.eta_label.setText("stopped" if r.cancelled else "done")
            self.activity.setText("stopped" if r.cancelled else "done")
            # the run's own count is the authority: the log may have missed some
            reasons = dict(getattr(r, "failure_messages", {}) or self.failure_reasons)
            if r.failures:
                self.failure_reasons = Counter(reasons)
                self._failure_tooltip()
                self.failuresExplained.emit(
                    f"{r.failures} of {r.evaluations} evaluations failed", group_failures(reasons)
                )
        else:
            self.eta_label.setText("failed")
            self.activity.setText("")
            self.best_label.setText(f"run failed: {outcome.error}")
            self.best_label.setToolTip(outcome.error)
        self._finish()
        self.runFinished.emit(outcome)

    def _finish(self) -> None:
        logger = logging.getLogger(AGA_LOGGER)
        if self._failure_handler in logger.handlers:
            logger.removeHandler(self._failure_handler)
            logger.setLevel(getattr(self, "_logger_level", logging.NOTSET))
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
        for w in (self.population, self.generations, self.seed, self.workers, self.scheduler,
                  self.width_variables, self.refine):
            w.setEnabled(not running)
        # a cluster's size is its own: the local worker count does not apply
        self.workers.setEnabled(not running and not self.scheduler.text().strip())
