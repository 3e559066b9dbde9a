"""Where evaluations run: in this process, a process pool, or an injected map.

Every evaluator is an order-preserving ``map(xs) -> list[Evaluation]`` over
design tuples, so a run's history does not depend on which worker computed
what. Pool workers are started with 'spawn' or 'forkserver' (never 'fork': a
GUI parent's Qt and VTK state must not be inherited), receive the pickled
problem once in their initializer and ignore SIGINT, so that Ctrl-C reaches
only the parent, which cancels cleanly.
"""

from __future__ import annotations

import logging
import multiprocessing
import pickle
import signal
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from studio.lifeline import die_with_parent
from studio.optimize.problem import Evaluation, Problem, failed

log = logging.getLogger(__name__)

MapFn = Callable[[Callable, Iterable], Iterable]

#: the problem of this worker process, set once by the pool initializer
_WORKER_PROBLEM: Problem | None = None


def evaluate_safely(problem: Problem, x: Sequence[float]) -> Evaluation:
    """``problem.evaluate(x)``, turning an exception into a failed evaluation.

    The protocol says evaluate never raises; this is the net under it, so one
    bad design can never end a run of thousands.
    """
    try:
        result = problem.evaluate(np.asarray(x, dtype=float))
    except Exception as exc:  # noqa: BLE001 - any failure of one design is a penalty
        return failed(problem, f"evaluate raised {type(exc).__name__}: {exc}")
    if not isinstance(result, Evaluation):
        return failed(problem, f"evaluate returned {type(result).__name__}, not Evaluation")
    if not np.isfinite(result.fitness):
        return failed(problem, f"non-finite fitness {result.fitness}", **result.extra)
    return result


class EvaluateTask:
    """A picklable ``x -> Evaluation`` carrying its problem, for injected maps
    (a cluster engine ships it with each task or once per node)."""

    def __init__(self, problem: Problem):
        self.problem = problem

    def __call__(self, x: Sequence[float]) -> Evaluation:
        return evaluate_safely(self.problem, x)


def _init_worker(problem_bytes: bytes) -> None:
    global _WORKER_PROBLEM
    die_with_parent()  # a killed studio or CLI must not leave its workers running
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER_PROBLEM = pickle.loads(problem_bytes)


def _evaluate_in_worker(x: Sequence[float]) -> Evaluation:
    assert _WORKER_PROBLEM is not None, "worker started without its problem"
    return evaluate_safely(_WORKER_PROBLEM, x)


class Evaluator:
    """Order-preserving batch evaluation; a context manager that owns its pool.

    ``workers == 1`` evaluates in this process unless ``in_process`` is
    False (a GUI keeps its own thread free of Python-heavy solves: a
    one-worker pool); ``map_fn`` (any ``map(fn, iterable)``) replaces the
    pool and is given an :class:`EvaluateTask`.
    """

    def __init__(
        self,
        problem: Problem,
        workers: int = 1,
        map_fn: MapFn | None = None,
        mp_context: str = "spawn",
        in_process: bool | None = None,
    ):
        self.problem = problem
        self.workers = workers
        self._in_process = workers == 1 if in_process is None else in_process
        self._map_fn = map_fn
        self._mp_context = mp_context
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> Evaluator:
        if self._map_fn is None and not self._in_process:
            # pickle here, so an unpicklable problem fails loudly in the parent
            self._problem_bytes = pickle.dumps(self.problem)
            self._start_pool()
        return self

    def _start_pool(self) -> None:
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(self._mp_context),
            initializer=_init_worker,
            initargs=(self._problem_bytes,),
        )

    def _restart_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._start_pool()

    def _isolate(self, xs: Sequence[tuple[float, ...]]) -> list[Evaluation]:
        """Evaluate one design at a time on a fresh pool, so that a design
        which kills its worker (a crash in compiled code, out of memory) is
        penalised alone instead of ending the run."""
        results = []
        for x in xs:
            try:
                results.append(self._pool.submit(_evaluate_in_worker, x).result())
            except BrokenProcessPool:
                log.warning("a worker process died evaluating %s", x)
                results.append(failed(self.problem, "the worker process died evaluating it"))
                self._restart_pool()
        return results

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map(self, xs: Sequence[tuple[float, ...]]) -> list[Evaluation]:
        """Evaluations of ``xs`` in the same order."""
        if not xs:
            return []
        if self._map_fn is not None:
            results = list(self._map_fn(EvaluateTask(self.problem), xs))
        elif self._pool is not None:
            try:
                results = list(self._pool.map(_evaluate_in_worker, xs))
            except BrokenProcessPool:
                self._restart_pool()
                results = self._isolate(xs)
        else:
            results = [evaluate_safely(self.problem, x) for x in xs]
        if len(results) != len(xs):
            raise RuntimeError(f"map returned {len(results)} results for {len(xs)} designs")
        return results
