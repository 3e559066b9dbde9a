"""Fitness evaluations on a running Dask cluster (dask.distributed).

:class:`ClusterEvaluator` is the evaluation map of :mod:`studio.optimize.aga`
(the seam the local process pool uses) with a Dask scheduler behind it:
``map(xs)`` cuts the designs into batches of ``batch``, submits one task per
batch and returns the evaluations in the order of ``xs``, whichever worker
answers first, so a run's history is the same as a local run's, bit for bit.
The parent keeps the cache, the generator and the checkpoints; workers only
evaluate.

Faults:

- a worker that dies: the scheduler re-runs the tasks it was processing on
  another worker (Dask's own resubmission); only those designs are evaluated
  again. A design that kills every worker it runs on (Dask's ``KilledWorker``
  after ``distributed.scheduler.allowed-failures`` deaths) is re-run alone and
  then penalised, as the local pool does;
- a scheduler that goes away: :class:`ClusterLostError`, one line; the run
  stops and its last checkpoint resumes anywhere, also locally;
- a worker running other code (another package version or source; see
  :func:`code_version`) is refused: :class:`CodeVersionError` names the
  worker and both versions.

``distributed`` is imported only here and only when a scheduler is used: it is
the ``cluster`` extra of the package, which workers install without the GUI.
"""

from __future__ import annotations

import hashlib
import logging
import math
import pickle
import re
import subprocess
import threading
import time
import uuid
from collections.abc import Sequence
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path

import studio
from studio.geometry.errors import StudioInputError
from studio.optimize.evaluation_map import evaluate_safely
from studio.optimize.problem import Evaluation, Problem, failed

log = logging.getLogger(__name__)

#: designs per task by default: a solve takes 0.05-1.5 s (0.6 s of a worker
#: on average for the hemisphere), a task's round trip through the scheduler
#: 13 ms on this loopback (62 ms with the 2 cores loaded x8; docs/cluster.md),
#: so two designs a task keep the overhead at 1-5 % while a lost worker costs
#: at most two re-solves
DEFAULT_BATCH = 2

#: scheme://host:port, or host:port (Dask's default scheme is tcp)
_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ucx|ws|wss|inproc)://)?(?:\[[0-9a-fA-F:.]+\]|[^\s/:\[\]]+)(?::\d+)?(?:/\S*)?$")

#: the key prefix of this module's tasks, so the scheduler's records name them
TASK_PREFIX = "studio-evaluate"


def check_address(address: str) -> str:
    """The scheduler address, stripped; ValueError (one line) if it is not one."""
    text = address.strip() if isinstance(address, str) else ""
    if not text or not _ADDRESS.match(text):
        raise ValueError(f"scheduler must be an address like tcp://HOST:8786, got {address!r}")
    return text


class ClusterError(StudioInputError):
    """The cluster cannot evaluate for this run: one line, naming the scheduler."""


class ClusterLostError(ClusterError):
    """The scheduler went away during the run."""


class CodeVersionError(ClusterError):
    """A worker runs other code than this process."""


# -- code version --------------------------------------------------------------


@dataclass(frozen=True)
class CodeVersion:
    """What code evaluates: the package version, a hash of its compute
    sources and, when the package sits in a git checkout, the commit."""

    package: str
    source: str  # sha256 (hex) of studio/**.py and **.json, studio/gui excepted
    commit: str | None = None

    def matches(self, other: CodeVersion) -> bool:
        """Same package version and same sources (the commit is only a name:
        an uncommitted edit keeps the commit and changes the sources)."""
        return (self.package, self.source) == (other.package, other.source)

    def __str__(self) -> str:
        commit = self.commit[:10] if self.commit else "unknown"
        return f"buckle-studio {self.package}, source {self.source[:12]}, commit {commit}"


_VERSION: CodeVersion | None = None
_VERSION_LOCK = threading.Lock()


def source_hash(root: Path | None = None) -> str:
    """sha256 of the package's compute sources: every ``.py`` and ``.json``
    under ``studio/`` except ``studio/gui`` (which workers never import),
    by relative path and content, so a worker with any other solver, design
    or preset code hashes differently."""
    root = Path(studio.__file__).resolve().parent if root is None else root
    digest = hashlib.sha256()
    files = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".json") and p.is_file()
                   and "__pycache__" not in p.parts and p.relative_to(root).parts[0] != "gui")
    for path in files:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _git_commit(root: Path) -> str | None:
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def code_version() -> CodeVersion:
    """This process's :class:`CodeVersion` (computed once per process)."""
    global _VERSION
    with _VERSION_LOCK:
        if _VERSION is None:
            package_dir = Path(studio.__file__).resolve().parent
            _VERSION = CodeVersion(package=studio.__version__, source=source_hash(package_dir),
                                   commit=_git_commit(package_dir.parent))
        return _VERSION


def refusal(worker: str, theirs: CodeVersion, ours: CodeVersion) -> str:
    """The one-line refusal of a worker running other code."""
    return (f"Dask worker {worker} runs other code: {theirs} there, {ours} here; install "
            "this studio's code on it (or stop it) so that results stay reproducible")


# -- the worker side ----------------------------------------------------------------

#: problems of this worker process by the digest of their pickle (a few runs at most)
_PROBLEMS: dict[str, Problem] = {}
#: one evaluation at a time per process: the solver's per-surface memos are
#: not shared between threads (run workers with --nthreads 1 to use every core)
_EVALUATE_LOCK = threading.Lock()


def _worker_code_version() -> CodeVersion:
    return code_version()


def _worker_problem(digest: str, blob: bytes) -> Problem:
    problem = _PROBLEMS.get(digest)
    if problem is None:
        # our own pickle of the run's problem, sent by the parent; never a user file
        problem = pickle.loads(blob)
        if len(_PROBLEMS) >= 4:
            _PROBLEMS.pop(next(iter(_PROBLEMS)))
        _PROBLEMS[digest] = problem
    return problem


def evaluate_batch(expected: CodeVersion, digest: str, blob: bytes,
                   xs: Sequence[tuple[float, ...]]) -> list[Evaluation]:
    """A Dask task: the evaluations of ``xs`` on this worker, in order.

    Refuses (:class:`CodeVersionError`) when this worker's code is not the
    parent's ``expected`` one: a worker that joined after the run's check.
    """
    mine = code_version()
    if not mine.matches(expected):
        from distributed import get_worker

        raise CodeVersionError(refusal(get_worker().address, mine, expected))
    problem = _worker_problem(digest, blob)
    with _EVALUATE_LOCK:
        return [evaluate_safely(problem, x) for x in xs]


def noop_batch(expected: CodeVersion, digest: str, blob: bytes,  # noqa: ARG001 - as evaluate_batch
               xs: Sequence[tuple[float, ...]]) -> int:
    """A task as :func:`evaluate_batch`'s, without the evaluations: its round
    trip is the scheduling overhead (``studio bench optimize --scheduler``)."""
    return len(xs)


# -- the parent side ----------------------------------------------------------------


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ClusterError("a Dask scheduler needs the 'distributed' package: pip install "
                           "'buckle-studio[cluster]'") from None
    return distributed


class ClusterEvaluator:
    """Order-preserving batch evaluation on the Dask scheduler at ``address``;
    a context manager that owns its client (not the cluster).

    At most ``batch`` designs go into one task (default :data:`DEFAULT_BATCH`),
    fewer when a map call has fewer designs than ``batch`` per worker thread;
    ``connect_timeout`` (s) bounds the connection and a lost scheduler's
    reconnection attempts, ``worker_timeout`` (s) the wait for a first worker.
    """

    def __init__(self, problem: Problem, address: str, batch: int | None = None,
                 connect_timeout: float = 20.0, worker_timeout: float = 60.0):
        self.problem = problem
        self.address = check_address(address)
        self.batch = DEFAULT_BATCH if batch is None else int(batch)
        if self.batch < 1:
            raise ValueError("batch must be >= 1")
        self.connect_timeout = connect_timeout
        self.worker_timeout = worker_timeout
        self.threads = 0  # worker threads of the cluster when the run started
        self.tasks = 0  # tasks submitted by this evaluator
        self._client = None
        self._run_id = uuid.uuid4().hex[:12]
        self._version = code_version()
        # pickle here, so an unpicklable problem fails loudly in the parent
        self._blob = pickle.dumps(problem)
        self._digest = hashlib.sha256(self._blob).hexdigest()

    # -- connection -----------------------------------------------------------

    def __enter__(self) -> ClusterEvaluator:
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def connect(self) -> None:
        """Connect, wait for a worker, and refuse workers running other code."""
        distributed = _distributed()
        try:
            self._client = distributed.Client(self.address, timeout=self.connect_timeout,
                                              set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"cannot reach the Dask scheduler at {self.address}: "
                               f"{_one_line(exc)}") from None
        try:
            try:
                self._client.wait_for_workers(1, timeout=self.worker_timeout)
            except (OSError, TimeoutError):
                raise ClusterError(f"no Dask worker joined the scheduler at {self.address} "
                                   f"within {self.worker_timeout:g} s") from None
            self.check_workers()
            workers = self._client.scheduler_info(n_workers=-1)["workers"]
        except BaseException:
            self.close()  # __exit__ never runs for a failed __enter__
            raise
        self.threads = sum(int(w.get("nthreads", 1)) for w in workers.values()) or 1
        log.info("Dask scheduler %s: %d workers, %d threads, %d designs a task, %s",
                 self.address, len(workers), self.threads, self.batch, self._version)

    def check_workers(self) -> None:
        """Refuse the run if any worker runs other code or cannot import the studio."""
        try:
            versions = self._client.run(_worker_code_version, on_error="return")
        except (OSError, TimeoutError) as exc:
            raise ClusterLostError(self._lost(exc)) from None
        for worker, theirs in sorted(versions.items()):
            if not isinstance(theirs, CodeVersion):
                raise ClusterError(
                    f"Dask worker {worker} cannot run the studio's code: {_one_line(theirs)} "
                    "(install buckle-studio[cluster] on the workers)")
            if not theirs.matches(self._version):
                raise CodeVersionError(refusal(worker, theirs, self._version))

    def close(self) -> None:
        """Close the client (never the cluster: it is the lab's, not the run's)."""
        client, self._client = self._client, None
        if client is not None:
            try:
                self._log_departures(client)
                client.close(timeout=self.connect_timeout)
            except Exception as exc:  # noqa: BLE001 - a lost scheduler has nothing to close
                log.debug("closing the Dask client: %s", exc)

    def departures(self) -> list[dict]:
        """Workers that left while this evaluator was connected, each with this
        run's tasks it was processing (which the scheduler ran again elsewhere):
        ``[{"worker": address, "tasks": [key, ...]}, ...]``."""
        return self._departures(self._client) if self._client is not None else []

    def _departures(self, client) -> list[dict]:
        out = []
        for _, msg in client.get_events("all"):
            if not isinstance(msg, dict) or msg.get("action") != "remove-worker":
                continue
            mine = [str(k) for k in msg.get("processing-tasks", ()) if self._run_id in str(k)]
            if mine:
                out.append({"worker": msg.get("worker"), "tasks": mine})
        return out

    def _log_departures(self, client) -> None:
        if client.status != "running":
            return
        for gone in self._departures(client):
            log.warning("Dask worker %s left during the run; the scheduler re-ran its %d "
                        "task(s) of this run elsewhere", gone["worker"], len(gone["tasks"]))

    def _lost(self, exc: BaseException | None = None) -> str:
        why = f" ({_one_line(exc)})" if exc is not None and str(exc) else ""
        return f"the Dask scheduler at {self.address} went away{why}"

    # -- evaluation -------------------------------------------------------------

    @property
    def chunk_hint(self) -> int:
        """Designs per map call: two tasks per worker thread, so that workers
        never wait for the parent between tasks of one chunk."""
        return 2 * max(1, self.threads) * self.batch

    def submit(self, fn, xs: Sequence[tuple[float, ...]]):
        """One task of ``fn`` (:func:`evaluate_batch` or :func:`noop_batch`) on ``xs``."""
        if self._client is None:
            raise ClusterLostError(self._lost())
        key = f"{TASK_PREFIX}-{self._run_id}-{self.tasks}"
        self.tasks += 1
        try:
            return self._client.submit(fn, self._version, self._digest, self._blob,
                                       [tuple(x) for x in xs], key=key, pure=False)
        except (OSError, TimeoutError, CancelledError, RuntimeError) as exc:
            raise ClusterLostError(self._lost(exc)) from None

    def map(self, xs: Sequence[tuple[float, ...]]) -> list[Evaluation]:
        """Evaluations of ``xs`` in the same order."""
        xs = [tuple(x) for x in xs]
        if not xs:
            return []
        # never fewer tasks than worker threads: a large cluster given a small
        # generation evaluates one design a task rather than leave workers idle
        per_task = max(1, min(self.batch, math.ceil(len(xs) / max(1, self.threads))))
        batches = [xs[i : i + per_task] for i in range(0, len(xs), per_task)]
        futures = [self.submit(evaluate_batch, b) for b in batches]
        try:
            outcomes = [self._outcome(future) for future in futures]
        finally:
            for future in futures:
                future.release()
        results: list[Evaluation] = []
        for outcome, batch in zip(outcomes, batches, strict=True):
            results.extend(self._isolate(batch) if outcome is None else outcome)
        if len(results) != len(xs):
            raise RuntimeError(f"the cluster returned {len(results)} results for {len(xs)} designs")
        return results

    def _outcome(self, future) -> list[Evaluation] | None:
        """The evaluations of one task; None when Dask gave up on it because
        the workers running it died (KilledWorker)."""
        distributed = _distributed()
        try:
            return list(future.result())
        except distributed.KilledWorker:
            return None
        except CodeVersionError:
            raise
        except CancelledError:
            # Dask's reason is a paragraph; the connection is what was lost
            raise ClusterLostError(self._lost(ConnectionError("connection lost"))) from None
        except (OSError, TimeoutError) as exc:
            raise ClusterLostError(self._lost(exc)) from None
        except Exception as exc:  # noqa: BLE001 - evaluate_safely caught the design's own
            # what remains is the worker's environment (unpickling the problem,
            # a missing module): no design can be evaluated there
            raise ClusterError(f"a Dask worker of {self.address} cannot evaluate: "
                               f"{type(exc).__name__}: {_one_line(exc)}") from None

    def _isolate(self, batch: list[tuple[float, ...]]) -> list[Evaluation]:
        """Re-run the designs of a task Dask gave up on one at a time, alone:
        a task that was only on a worker another design killed succeeds now,
        and only a design that kills workers by itself is penalised (as in
        the local pool)."""
        out = []
        for x in batch:
            future = self.submit(evaluate_batch, [x])
            try:
                outcome = self._outcome(future)
            finally:
                future.release()
            if outcome is None:
                log.warning("Dask workers died evaluating %s", x)
                outcome = [failed(self.problem, "the worker process died evaluating it")]
            out.extend(outcome)
        return out

    def scheduling_overhead(self, tasks: int = 20) -> float:
        """Median round trip (s) of a task of one batch that evaluates
        nothing: what each task adds to its solves."""
        times = []
        x = tuple(0.5 * (float(lo) + float(up))
                  for lo, up in zip(self.problem.lower, self.problem.upper, strict=True))
        for _ in range(max(1, tasks)):
            t0 = time.perf_counter()
            future = self.submit(noop_batch, [x] * self.batch)
            try:
                future.result()
            finally:
                future.release()
            times.append(time.perf_counter() - t0)
        times.sort()
        return times[len(times) // 2] if times else math.nan


def quiet_dask_logs(level: int = logging.CRITICAL) -> None:
    """Keep dask.distributed's own log (a lost scheduler's tracebacks, its
    reconnection attempts) off a user's terminal: the run says what happened
    in one line. ``studio optimize -v`` leaves it on."""
    for name in ("distributed", "distributed.client", "distributed.batched",
                 "distributed.comm", "distributed.core", "tornado.application"):
        logging.getLogger(name).setLevel(level)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def compare_with_local(problem: Problem, settings, local, address: str,
                       batch: int | None = None, state=None) -> dict:
    """Run ``problem`` with ``settings`` on the Dask scheduler at ``address``
    and compare with ``local``, the same run on the local pool: evaluations
    per second of both, whether the results are the same, and the scheduling
    overhead (the median round trip of an empty task against the worker time
    of the designs a task carries). For ``studio bench optimize --scheduler``."""
    from dataclasses import replace

    from studio.optimize.aga import run

    result = run(problem, replace(settings, scheduler=address, batch=batch), state)
    with ClusterEvaluator(problem, address, batch) as evaluator:
        round_trip = evaluator.scheduling_overhead(30)
        threads, per_task = evaluator.threads, evaluator.batch

    def rate(r) -> float | None:
        return r.evaluations / r.wall_time if r.wall_time > 0 else None

    # worker seconds per evaluation of the local run: its wall time on its workers
    per_eval = (local.wall_time * settings.n_workers / local.evaluations
                if local.evaluations else None)
    same = ([repr(r.deterministic()) for r in result.history]
            == [repr(r.deterministic()) for r in local.history] and result.best_x == local.best_x)
    local_rate, cluster_rate = rate(local), rate(result)
    return {
        "scheduler": address,
        "threads": threads,
        "batch": per_task,
        "evaluations": result.evaluations,
        "wall_time": result.wall_time,
        "evaluations_per_second": cluster_rate,
        "local_evaluations_per_second": local_rate,
        "ratio_to_local": cluster_rate / local_rate if cluster_rate and local_rate else None,
        "same_result": same,
        "task_round_trip": round_trip,
        "worker_seconds_per_evaluation": per_eval,
        "overhead_fraction": round_trip / (per_task * per_eval) if per_eval else None,
    }


def comparison_line(fig: dict) -> str:
    """One line of :func:`compare_with_local`'s figures."""
    def num(v, fmt):
        return "--" if v is None else format(v, fmt)

    share = fig["overhead_fraction"]

    threads = f"{fig['threads']} worker thread{'s' if fig['threads'] != 1 else ''}"
    return (f"on {fig['scheduler']} ({threads}, at most {fig['batch']} designs a "
            f"task): {fig['evaluations']} evaluations in {fig['wall_time']:.1f} s = "
            f"{num(fig['evaluations_per_second'], '.2f')} evaluations/s, "
            f"{num(fig['ratio_to_local'], '.2f')} x the local pool's "
            f"{num(fig['local_evaluations_per_second'], '.2f')}; "
            f"{'same result' if fig['same_result'] else 'A DIFFERENT RESULT'}; a task's round trip "
            f"{1e3 * fig['task_round_trip']:.1f} ms = "
            f"{num(None if share is None else 100 * share, '.2f')} % of its designs' worker time")
