"""Progress reports of a run and the thread-safe state a GUI drives it with.

Modelled on Orange3's ``TaskState``: the run is a plain function that
reports and polls; the caller (a GUI thread, the CLI's signal handler) only
requests cancel, pause and resume.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from studio.optimize.problem import Evaluation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GenerationReport:
    """What the run tells its state after every generation."""

    generation: int  # 0 = the initial population
    generations: int  # planned number of generations after the initial one
    best_fitness: float  # δ̄ of the best design so far (fraction)
    best_errors: dict[str, float]  # its δC, δe3*, δe1*, δθ, ...
    mean_fitness: float  # mean δ̄ of this generation's successful designs
    evaluations: int  # problem evaluations so far (cache hits not counted)
    failures: int  # failed evaluations so far
    wall_time: float  # s since the run started (summed over resumed parts)
    best_x: tuple[float, ...]
    best_evaluation: Evaluation
    best_design: dict = field(default_factory=dict)  # problem.describe(best_x)
    eta: float = float("nan")  # s, estimated time to the last generation
    diversity: float = float("nan")  # spread of this generation, box units (0: all copies)
    distinct: int = 0  # different designs in this generation
    restarts: int = 0  # restarts of the search so far

    @property
    def progress(self) -> float:
        """Fraction of the planned generations done, in [0, 1]."""
        return 1.0 if self.generations <= 0 else min(1.0, self.generation / self.generations)


class State(Protocol):
    """What :func:`studio.optimize.run` needs from its state argument."""

    def report(self, progress: GenerationReport) -> None: ...

    def cancelled(self) -> bool: ...

    def paused(self) -> bool: ...


class RunState:
    """Cancel, pause and resume flags plus report callbacks; thread-safe.

    Callbacks run on the optimiser's thread: a GUI forwards them to its own
    thread (e.g. through a Qt signal) rather than touching widgets there.
    """

    def __init__(self, on_report: Callable[[GenerationReport], None] | None = None):
        self._cancel = threading.Event()
        self._running = threading.Event()  # cleared while paused
        self._running.set()
        #: set while the run is actually held by a pause (a GUI can show "paused")
        self.holding = threading.Event()
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[GenerationReport], None]] = []
        self.last_report: GenerationReport | None = None
        if on_report is not None:
            self.add_callback(on_report)

    def add_callback(self, callback: Callable[[GenerationReport], None]) -> None:
        with self._lock:
            self._callbacks.append(callback)

    def report(self, progress: GenerationReport) -> None:
        with self._lock:
            self.last_report = progress
            callbacks = list(self._callbacks)
        for callback in callbacks:
            try:
                callback(progress)
            except Exception:  # a broken view must not end a long run
                log.exception("progress callback %r failed", callback)

    def request_cancel(self) -> None:
        self._cancel.set()
        self._running.set()  # a paused run must wake up to notice

    def request_pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def cancelled(self) -> bool:
        return self._cancel.is_set()

    def paused(self) -> bool:
        return not self._running.is_set()

    def wait_while_paused(self) -> None:
        """Block the run until resumed or cancelled."""
        self.holding.set()
        try:
            self._running.wait()
        finally:
            self.holding.clear()
