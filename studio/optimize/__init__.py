"""The adaptive genetic algorithm (DEAP) and its background run with progress,
cancel, pause and checkpoints. Imports studio.assembly.

Use::

    from studio.optimize import AGASettings, RunState, run
    result = run(problem, AGASettings(generations=50, workers=2), RunState())
"""

from studio.optimize.aga import run
from studio.optimize.background import submit
from studio.optimize.checkpoint import Checkpoint, load_checkpoint
from studio.optimize.problem import ERROR_KEYS, Evaluation, Problem, failed
from studio.optimize.result import GenerationRecord, Refinement, RunResult
from studio.optimize.settings import AGASettings
from studio.optimize.state import GenerationReport, RunState

__all__ = [
    "AGASettings",
    "Checkpoint",
    "ERROR_KEYS",
    "Evaluation",
    "GenerationRecord",
    "GenerationReport",
    "Problem",
    "Refinement",
    "RunResult",
    "RunState",
    "failed",
    "load_checkpoint",
    "run",
    "submit",
]
