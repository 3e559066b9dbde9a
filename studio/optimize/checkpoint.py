"""Checkpoints: everything a run needs to continue exactly where it stopped.

Written after every generation as JSON data, never a pickle (unpickling a
file can run code): ``{"format": "buckle-studio-checkpoint", "version": 2,
"problem": {"fingerprint": sha256, "identity": {...}}, ...}``. Floats are
written by ``repr`` and so read back bit for bit; NaN and Infinity, which
evaluations may hold, use Python's JSON extension tokens. The file is
written atomically (studio.design.fileio.atomic_write), so a crash or Ctrl-C
mid-write never leaves a truncated checkpoint behind.

The problem's identity is everything that changes a fitness (the surface,
strategy, material, mesh, weights, which variables and their bounds): resume
compares it with the problem at hand and refuses, naming what differs.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import random
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from studio.design.fileio import FileError, atomic_write, decode_text, parse_json, read_bytes
from studio.geometry.errors import StudioInputError
from studio.optimize.problem import Evaluation
from studio.optimize.result import GenerationRecord
from studio.optimize.settings import AGASettings

CHECKPOINT_FORMAT = "buckle-studio-checkpoint"
#: 1 was a pickle ("studio.optimize.checkpoint/1"), which is never loaded
CHECKPOINT_VERSION = 2
FORMAT = f"{CHECKPOINT_FORMAT}/{CHECKPOINT_VERSION}"
#: a 50 x 500 run with its whole evaluation cache is ~15 MB
MAX_CHECKPOINT_BYTES = 256 * 1024 * 1024
_PICKLE_MARK = b"\x80"


class CheckpointError(StudioInputError, ValueError):
    """A file ``--resume`` cannot continue: not a checkpoint, damaged, newer,
    or of another problem. The message is one line naming the file or field."""


@dataclass
class Checkpoint:
    """The run's state at the end of ``generation``."""

    generation: int
    population: list  # creator.Individual with their fitness values
    hall_of_fame: object  # deap.tools.HallOfFame
    history: list[GenerationRecord]
    rng_state: object  # random.Random.getstate()
    settings: dict  # AGASettings.to_dict()
    cache: dict[tuple[float, ...], Evaluation]
    counters: dict[str, int]  # evaluations, failures, cache_hits
    failure_messages: dict[str, int]
    wall_time: float  # s spent so far
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    problem: dict = field(default_factory=dict)  # problem_identity() of the run's problem
    # CMA-ES's distribution (centroid, sigma, C, pc, ps, update_count), in box
    # units; None for the AGA, whose state is its population
    strategy: dict | None = None
    format: str = FORMAT

    @property
    def fingerprint(self) -> str:
        return fingerprint(self.problem)


# -- the problem's identity ------------------------------------------------------


def _plain(value: Any) -> Any:
    """JSON data of nested dicts/lists/tuples of numpy or Python scalars."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def problem_identity(problem) -> dict:
    """What makes ``problem``'s fitness what it is, as JSON data: its type,
    variables, bounds and penalty, plus ``problem.identity()`` when it has one
    (a problem without it is identified by type, variables and bounds only)."""
    ident = getattr(problem, "identity", None)
    # the problem's own fields first: a refusal names the first differences
    out = {"problem": _plain(ident())} if callable(ident) else {}
    out.update({
        "type": f"{type(problem).__module__}.{type(problem).__qualname__}",
        "names": [str(n) for n in problem.names],
        "lower": [float(v) for v in problem.lower],
        "upper": [float(v) for v in problem.upper],
        "penalty": float(problem.penalty),
    })
    return out


def fingerprint(identity: dict) -> str:
    """sha256 of the canonical JSON of a problem identity."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out or {prefix: {}}
    return {prefix: value}


def differences(here: dict, there: dict, limit: int = 3) -> list[str]:
    """The fields in which two problem identities differ, first ``limit`` of them."""
    a, b = _flatten(here), _flatten(there)
    keys = list(a) + [k for k in b if k not in a]
    out = []
    for k in keys:
        if a.get(k, "<none>") != b.get(k, "<none>"):
            name = k.removeprefix("problem.")  # the problem's own fields read best bare
            out.append(f"{name} is {_short(a.get(k, '<none>'))} here but "
                       f"{_short(b.get(k, '<none>'))} in the checkpoint")
    if len(out) > limit:
        out = out[:limit] + [f"{len(out) - limit} more"]
    return out


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def check_problem(checkpoint: Checkpoint, problem) -> None:
    """CheckpointError, naming what differs, unless ``checkpoint`` is of ``problem``."""
    here = problem_identity(problem)
    if fingerprint(here) != checkpoint.fingerprint:
        diff = differences(here, checkpoint.problem) or ["its fingerprint"]
        raise CheckpointError("checkpoint is for another problem: " + "; ".join(diff))


# -- writing -------------------------------------------------------------------------


def _fitness(ind) -> list[float]:
    return [float(v) for v in ind.fitness.values]


def checkpoint_data(ck: Checkpoint) -> dict:
    """The JSON data of a checkpoint (see the module notes)."""
    data = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "problem": {"fingerprint": fingerprint(ck.problem), "identity": ck.problem},
        "generation": int(ck.generation),
        "population": [{"x": [float(v) for v in ind], "fitness": _fitness(ind)}
                       for ind in ck.population],
        "hall_of_fame": {
            "maxsize": int(ck.hall_of_fame.maxsize),
            "items": [{"x": [float(v) for v in ind], "fitness": _fitness(ind)}
                      for ind in ck.hall_of_fame],
        },
        "history": [_plain(asdict(r)) for r in ck.history],
        "rng_state": _plain(ck.rng_state),
        "settings": _plain(ck.settings),
        "cache": [
            {"x": [float(v) for v in x], "fitness": float(ev.fitness),
             "errors": {str(k): float(v) for k, v in ev.errors.items()}, "ok": bool(ev.ok),
             "message": str(ev.message), "extra": _plain(ev.extra)}
            for x, ev in ck.cache.items()
        ],
        "counters": {str(k): int(v) for k, v in ck.counters.items()},
        "failure_messages": {str(k): int(v) for k, v in ck.failure_messages.items()},
        "wall_time": float(ck.wall_time),
        "names": list(ck.names),
        "lower": [float(v) for v in ck.lower],
        "upper": [float(v) for v in ck.upper],
    }
    if ck.strategy is not None:  # an AGA checkpoint stays as it was
        data["strategy"] = _plain(ck.strategy)
    return data


def checkpoint_checksum(data: dict) -> str:
    """sha256 of the canonical JSON of a checkpoint's data without its checksum:
    a file edited or damaged after it was written is told apart from one that
    merely parses. default=repr: an evaluation's free-form ``extra`` may hold an
    object JSON has no form for; it is informative only and must not stop a run."""
    body = {k: v for k, v in data.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=True, default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def save_checkpoint(path: str | os.PathLike, checkpoint: Checkpoint) -> None:
    """Write ``checkpoint`` to ``path`` atomically (the folder is created)."""
    folder = os.path.dirname(os.fspath(path))
    if folder:
        os.makedirs(folder, exist_ok=True)
    data = checkpoint_data(checkpoint)
    data["checksum"] = checkpoint_checksum(data)
    text = json.dumps(data, allow_nan=True, separators=(",", ":"), default=repr)
    atomic_write(path, text + "\n", "checkpoint")


# -- reading --------------------------------------------------------------------------


class _Reader:
    """Typed access to checkpoint data; a missing or ill-typed field is a
    CheckpointError naming its path."""

    def __init__(self, path: str):
        self.path = path

    def bad(self, where: str, why: str) -> CheckpointError:
        return CheckpointError(f"{self.path} is a damaged checkpoint: {where} {why}")

    def get(self, obj: Any, key: str, types, where: str):
        if not isinstance(obj, dict) or key not in obj:
            raise self.bad(where, "is missing")
        value = obj[key]
        allowed = types if isinstance(types, tuple) else (types,)
        # bool is an int to isinstance, never to a checkpoint
        if not isinstance(value, allowed) or (isinstance(value, bool) and bool not in allowed):
            raise self.bad(where, f"has the wrong type ({type(value).__name__})")
        return value

    def floats(self, value: Any, where: str, n: int | None = None) -> list[float]:
        if not isinstance(value, list) or (n is not None and len(value) != n):
            raise self.bad(where, "must be a list" + ("" if n is None else f" of {n} numbers"))
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.bad(f"{where}[{i}]", "must be a number")
        return [float(v) for v in value]

    def individual(self, item: Any, where: str, n: int):
        from deap import creator

        ind = creator.Individual(self.floats(self.get(item, "x", list, f"{where}.x"),
                                             f"{where}.x", n))
        fit = self.floats(self.get(item, "fitness", list, f"{where}.fitness"), f"{where}.fitness")
        # a checkpoint is written after a complete generation: every individual
        # has been evaluated
        if len(fit) != 1:
            raise self.bad(f"{where}.fitness", "must hold one value")
        ind.fitness.values = tuple(fit)
        return ind


def _covariance(c: np.ndarray) -> bool:
    """True for a matrix CMA-ES can sample with: symmetric to rounding, positive
    definite, finite eigenvalues (an update writes it symmetric to ~1e-16)."""
    scale = float(np.max(np.abs(c))) if c.size else 0.0
    if not np.isfinite(scale) or scale == 0.0 or scale > 1e150:
        return False
    if np.max(np.abs(c - c.T)) > 1e-9 * scale:
        return False
    try:
        eig = np.linalg.eigvalsh(c)
    except np.linalg.LinAlgError:
        return False
    return bool(np.all(np.isfinite(eig)) and eig.min() > 0.0)


def _strategy(r: _Reader, data: dict, n: int, method: str) -> dict | None:
    """The CMA-ES state of a checkpoint, checked field by field."""
    if "strategy" not in data:
        if method == "cmaes":
            raise r.bad("strategy", "is missing (a CMA-ES run)")
        return None
    st = r.get(data, "strategy", dict, "strategy")

    def finite(values: list[float], where: str) -> list[float]:
        if not all(np.isfinite(values)):
            raise r.bad(where, "must be finite")
        return values

    out: dict = {}
    for key in ("centroid", "pc", "ps"):
        where = f"strategy.{key}"
        out[key] = finite(r.floats(r.get(st, key, list, where), where, n), where)
    # box units: a run restarts a distribution that strays this far (cmaes._BROKEN)
    if max((abs(v) for v in out["centroid"]), default=0.0) > 1e6:
        raise r.bad("strategy.centroid", "lies more than 1e6 boxes away")
    rows = r.get(st, "C", list, "strategy.C")
    if len(rows) != n:
        raise r.bad("strategy.C", f"must be a list of {n} rows")
    out["C"] = [finite(r.floats(row, f"strategy.C[{i}]", n), f"strategy.C[{i}]")
                for i, row in enumerate(rows)]
    if not _covariance(np.array(out["C"], dtype=float).reshape(n, n)):
        raise r.bad("strategy.C", "is not a symmetric positive definite matrix")
    sigma = float(r.get(st, "sigma", (int, float), "strategy.sigma"))
    if not (np.isfinite(sigma) and 0 < sigma <= 1e6):
        raise r.bad("strategy.sigma", "must be a positive number up to 1e6")
    out["sigma"] = sigma
    count = r.get(st, "update_count", int, "strategy.update_count")
    if count < 0:
        raise r.bad("strategy.update_count", "must be >= 0")
    out["update_count"] = count
    return out


def _read_data(path: str) -> dict:
    if not os.path.lexists(path):
        # callers (the GUI's submit) tell "nothing there" from "not a checkpoint"
        raise FileNotFoundError(errno.ENOENT, "no checkpoint", path)
    try:
        raw = read_bytes(path, "checkpoint", MAX_CHECKPOINT_BYTES)
    except FileError as exc:
        raise CheckpointError(str(exc)) from None
    if not raw.strip():
        raise CheckpointError(f"{path} is not a studio optimizer checkpoint: the file is empty")
    if raw.startswith(_PICKLE_MARK):
        raise CheckpointError(
            f"{path} is not a studio optimizer checkpoint this studio loads: it is a pickle "
            "(an older format; pickles are never loaded because they can run code), start "
            "the run again")
    try:
        data = parse_json(decode_text(raw, path), path, allow_nan=True)
    except FileError as exc:
        raise CheckpointError(f"{path} is not a studio optimizer checkpoint ({exc}; "
                              "truncated or damaged?)") from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        fmt = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"{path} is not a studio optimizer checkpoint "
                              f"(format {_short(fmt)}, expected {CHECKPOINT_FORMAT!r})")
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise CheckpointError(f"{path}: checkpoint version must be an integer, got "
                              f"{_short(version)}")
    if version > CHECKPOINT_VERSION:
        raise CheckpointError(f"{path}: checkpoint version {version} is newer than this studio "
                              f"reads ({CHECKPOINT_VERSION}); update Buckle Studio")
    if version < CHECKPOINT_VERSION:
        raise CheckpointError(f"{path}: checkpoint version {version} is an older format this "
                              "studio no longer reads; start the run again")
    return data


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    CheckpointError (a ValueError) for anything else: an empty, truncated,
    foreign, newer or damaged file, or a pickle. No code from the file runs.
    """
    # the individuals' classes live in studio.optimize.aga's creator setup
    from deap import tools

    import studio.optimize.aga  # noqa: F401

    path = os.fspath(path)
    data = _read_data(path)
    r = _Reader(path)
    prob = r.get(data, "problem", dict, "problem")
    identity = r.get(prob, "identity", dict, "problem.identity")
    stored = r.get(prob, "fingerprint", str, "problem.fingerprint")
    if fingerprint(identity) != stored:
        raise r.bad("problem.fingerprint", "does not match its problem (edited by hand?)")
    if r.get(data, "checksum", str, "checksum") != checkpoint_checksum(data):
        raise r.bad("checksum", "does not match its contents (edited or corrupted)")
    names = tuple(str(n) for n in r.get(data, "names", list, "names"))
    n = len(names)
    lower = tuple(r.floats(r.get(data, "lower", list, "lower"), "lower", n))
    upper = tuple(r.floats(r.get(data, "upper", list, "upper"), "upper", n))
    population = [r.individual(item, f"population[{i}]", n)
                  for i, item in enumerate(r.get(data, "population", list, "population"))]
    hof_data = r.get(data, "hall_of_fame", dict, "hall_of_fame")
    hof = tools.HallOfFame(r.get(hof_data, "maxsize", int, "hall_of_fame.maxsize"))
    hof.items = [r.individual(item, f"hall_of_fame.items[{i}]", n)
                 for i, item in enumerate(r.get(hof_data, "items", list, "hall_of_fame.items"))]
    # HallOfFame keeps its keys (the fitnesses) in ascending order, items best first
    hof.keys = [ind.fitness for ind in reversed(hof.items)]

    cache: dict[tuple[float, ...], Evaluation] = {}
    for i, item in enumerate(r.get(data, "cache", list, "cache")):
        where = f"cache[{i}]"
        x = tuple(r.floats(r.get(item, "x", list, f"{where}.x"), f"{where}.x", n))
        errors = r.get(item, "errors", dict, f"{where}.errors")
        cache[x] = Evaluation(
            fitness=float(r.get(item, "fitness", (int, float), f"{where}.fitness")),
            errors={str(k): float(v) for k, v in
                    zip(errors, r.floats(list(errors.values()), f"{where}.errors"), strict=True)},
            ok=r.get(item, "ok", bool, f"{where}.ok"),
            message=r.get(item, "message", str, f"{where}.message"),
            extra=r.get(item, "extra", dict, f"{where}.extra"),
        )
    history = []
    for i, rec in enumerate(r.get(data, "history", list, "history")):
        try:
            rec = dict(rec)
            rec["best_x"] = tuple(rec["best_x"])
            history.append(GenerationRecord(**rec))
        except (TypeError, KeyError, ValueError):
            raise r.bad(f"history[{i}]", "is not a generation record") from None
    state = r.get(data, "rng_state", list, "rng_state")
    if (len(state) != 3 or not isinstance(state[1], list)
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in state[1])):
        raise r.bad("rng_state", "is not a random.Random state")
    rng_state = (state[0], tuple(state[1]), state[2])
    try:
        random.Random().setstate(rng_state)
    except (TypeError, ValueError, OverflowError):
        raise r.bad("rng_state", "is not a random.Random state") from None
    r.get(data, "generation", int, "generation")
    settings = r.get(data, "settings", dict, "settings")
    try:
        stored = AGASettings.from_dict(settings)
    except (TypeError, ValueError) as exc:
        raise r.bad("settings", f"are not AGA settings ({exc})") from None
    if len(population) != stored.population:
        raise r.bad("population", f"holds {len(population)} individuals, not the "
                    f"{stored.population} of its settings")
    if population and not hof.items:
        raise r.bad("hall_of_fame.items", "is empty")
    counters = r.get(data, "counters", dict, "counters")
    failures = r.get(data, "failure_messages", dict, "failure_messages")
    for where, d in (("counters", counters), ("failure_messages", failures)):
        for k, v in d.items():
            if isinstance(v, bool) or not isinstance(v, int):
                raise r.bad(f"{where}.{k}", "must be an integer")
    ck = Checkpoint(
        generation=data["generation"],
        population=population,
        hall_of_fame=hof,
        history=history,
        rng_state=rng_state,
        settings=settings,
        cache=cache,
        counters=dict(counters),
        failure_messages=dict(failures),
        wall_time=float(r.get(data, "wall_time", (int, float), "wall_time")),
        names=names,
        lower=lower,
        upper=upper,
        problem=identity,
        strategy=_strategy(r, data, n, stored.method),
    )
    # the run looks every individual of the population and the hall of fame up
    missing = [k for ind in [*population, *hof.items]
               for k in [tuple(float(v) for v in ind)] if k not in cache]
    if missing:
        raise r.bad("cache", f"lacks the evaluation of individual {missing[0]}")
    return ck
