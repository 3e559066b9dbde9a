"""Checkpoints: everything a run needs to continue exactly where it stopped.

Written after every generation as a pickle (the individuals are DEAP
``creator`` classes, made at import of studio.optimize.aga), atomically: a
temp file in the same directory, then ``os.replace``, so a crash or Ctrl-C
mid-write never leaves a truncated checkpoint behind.
"""

from __future__ import annotations

import os
import pickle
import tempfile
from dataclasses import dataclass
from pathlib import Path

from studio.optimize.problem import Evaluation
from studio.optimize.result import GenerationRecord

FORMAT = "studio.optimize.checkpoint/1"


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
    format: str = FORMAT


def save_checkpoint(path: str | os.PathLike, checkpoint: Checkpoint) -> None:
    """Write ``checkpoint`` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(checkpoint, fh, protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Pickle runs code from the file: load only checkpoints you wrote.
    """
    # the individuals' classes live in studio.optimize.aga's creator setup
    import studio.optimize.aga  # noqa: F401

    with open(path, "rb") as fh:
        checkpoint = pickle.load(fh)
    if not isinstance(checkpoint, Checkpoint) or checkpoint.format != FORMAT:
        raise ValueError(f"{path} is not a studio optimizer checkpoint")
    return checkpoint
