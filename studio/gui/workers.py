"""Background work for the window: the single live-solve worker and task threads.

Two patterns, both from the design's Concurrency section:

- :class:`LatestRequestWorker` -- ONE worker thread computes a function of
  immutable request snapshots. A newer request replaces an older one that has
  not started yet (it is stale, never computed); results come back by signal
  and are applied by the GUI thread (napari ``_layer_slicer``). ``synchronous``
  runs the function in the caller's thread, for tests and ``--screenshot``.
- :class:`TaskThread` -- a long job written as a plain function ``fn(state)``
  (Orange3 ``TaskState``): the thread only starts it and forwards its result;
  progress goes through whatever callbacks the state carries, emitted as Qt
  signals from the worker thread (queued to the GUI by Qt).

Every thread started here is registered in :data:`LIVE_THREADS`, so the test
fixtures can fail a test that leaves one running.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from PySide6.QtCore import QObject, QThread, Signal, Slot

from studio.workspace.errors import is_refusal

_log = logging.getLogger(__name__)

#: threads started by the GUI that may still be running (weak: finished and
#: collected threads drop out by themselves)
LIVE_THREADS: weakref.WeakSet[QThread] = weakref.WeakSet()


@dataclass(frozen=True)
class Outcome:
    """What one computed request produced: a result or an error message."""

    request_id: int
    request: Any
    result: Any = None
    error: str = ""
    seconds: float = 0.0  # wall time of the computation

    @property
    def ok(self) -> bool:
        return not self.error


class _Slot:
    """A one-place mailbox: put() overwrites, take() empties (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._item: tuple[int, Any] | None = None

    def put(self, item: tuple[int, Any]) -> bool:
        """Store ``item``; True when it replaced a pending (now stale) one."""
        with self._lock:
            stale = self._item is not None
            self._item = item
            return stale

    def take(self) -> tuple[int, Any] | None:
        with self._lock:
            item, self._item = self._item, None
            return item


class _Runner(QObject):
    """Lives in the worker thread; computes whatever is in the mailbox."""

    computed = Signal(object)  # Outcome

    def __init__(self, fn: Callable[[Any], Any], mailbox: _Slot) -> None:
        super().__init__()
        self._fn = fn
        self._mailbox = mailbox

    @Slot()
    def process(self) -> None:
        item = self._mailbox.take()
        if item is None:  # a newer wake-up already took it
            return
        self.computed.emit(_compute(self._fn, *item))


def _compute(fn: Callable[[Any], Any], request_id: int, request: Any) -> Outcome:
    t0 = time.perf_counter()
    try:
        result = fn(request)
    except Exception as exc:  # noqa: BLE001 - to the status bar; a bug's traceback to the log
        if not is_refusal(exc):
            _log.error("a background computation failed", exc_info=exc)
        msg = str(exc) or type(exc).__name__
        return Outcome(request_id, request, error=msg, seconds=time.perf_counter() - t0)
    return Outcome(request_id, request, result=result, seconds=time.perf_counter() - t0)


class LatestRequestWorker(QObject):
    """Compute ``fn(request)`` on one worker thread, latest request wins.

    ``submit`` never blocks. ``finished`` carries an :class:`Outcome` (result
    or error) and is always delivered on the GUI thread. ``stale_count``
    counts requests replaced before they were computed.
    """

    finished = Signal(object)  # Outcome
    busyChanged = Signal(bool)
    _wake = Signal()

    def __init__(
        self, fn: Callable[[Any], Any], *, synchronous: bool = False, parent: QObject | None = None
    ) -> None:
        super().__init__(parent)
        self._fn = fn
        self.synchronous = synchronous
        self._mailbox = _Slot()
        self._next_id = 0
        self._in_flight = 0
        self.stale_count = 0
        self.computed_count = 0
        self._thread: QThread | None = None
        self._runner: _Runner | None = None

    # -- public ----------------------------------------------------------
    def submit(self, request: Any) -> int:
        """Queue ``request`` (dropping an older pending one); returns its id."""
        self._next_id += 1
        rid = self._next_id
        if self.synchronous:
            self._deliver(_compute(self._fn, rid, request), count=False)
            return rid
        self._ensure_thread()
        if self._mailbox.put((rid, request)):
            self.stale_count += 1
        else:
            self._in_flight += 1
            if self._in_flight == 1:
                self.busyChanged.emit(True)
        self._wake.emit()
        return rid

    @property
    def busy(self) -> bool:
        return self._in_flight > 0

    @property
    def in_flight(self) -> int:
        """Requests submitted and not yet delivered: the running one and a pending one."""
        return self._in_flight

    def shutdown(self) -> None:
        """Drop the pending request, let the running one end, stop the thread."""
        self._mailbox.take()
        if self._thread is not None:
            self._thread.quit()
            self._thread.wait()
            self._thread = None
            self._runner = None

    # -- internals ---------------------------------------------------------
    def _ensure_thread(self) -> None:
        if self._thread is not None:
            return
        self._thread = QThread()
        self._thread.setObjectName("live-solve")
        self._runner = _Runner(self._fn, self._mailbox)
        self._runner.moveToThread(self._thread)
        self._wake.connect(self._runner.process)  # queued: runner lives in the thread
        self._runner.computed.connect(self._on_computed)  # queued back to the GUI
        self._thread.finished.connect(self._runner.deleteLater)
        LIVE_THREADS.add(self._thread)
        self._thread.start()

    @Slot(object)
    def _on_computed(self, outcome: Outcome) -> None:
        self._deliver(outcome, count=True)

    def _deliver(self, outcome: Outcome, *, count: bool) -> None:
        self.computed_count += 1
        if count:
            self._in_flight = max(0, self._in_flight - 1)
            if self._in_flight == 0:
                self.busyChanged.emit(False)
        self.finished.emit(outcome)


class TaskThread(QThread):
    """Run ``fn()`` once in a thread; ``done`` carries its Outcome on the GUI thread.

    The job talks to the window only through Qt signals it emits itself (e.g.
    per-generation reports) and a state object the GUI may poke (cancel/pause).
    """

    done = Signal(object)  # Outcome

    def __init__(self, fn: Callable[[], Any], name: str, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._fn = fn
        self.setObjectName(name)
        LIVE_THREADS.add(self)

    def run(self) -> None:  # runs in the new thread
        t0 = time.perf_counter()
        try:
            result = self._fn()
        except Exception as exc:  # noqa: BLE001 - to the caller; a bug's traceback to the log
            if not is_refusal(exc):
                _log.error("a background task failed", exc_info=exc)
            detail = "".join(traceback.format_exception_only(exc)).strip()
            self.done.emit(Outcome(0, None, error=detail, seconds=time.perf_counter() - t0))
            return
        self.done.emit(Outcome(0, None, result=result, seconds=time.perf_counter() - t0))


def running_threads() -> list[QThread]:
    """GUI threads that are still running (for leak checks)."""
    return [t for t in list(LIVE_THREADS) if t.isRunning()]
