"""``studio optimize PRESET_OR_PROJECT``: the inverse design by the adaptive GA.

Shows one updating progress line on stderr, writes JSON with the best
variables, their errors, the per-generation history, the settings and, under
"solve", the full solve document of the best design (docs/optimizer.md).
Ctrl-C stops after the current evaluation chunk: the checkpoint of the last
complete generation stays, the partial result is written, exit status 130.
A second Ctrl-C aborts at once.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys
from typing import TextIO

from studio.cli import UserError, check_output, write_json
from studio.cli.design_cmd import add_profile_arguments


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "optimize",
        help="find the design variables that best reproduce the target (adaptive GA)",
        description="Minimise the weighted error delta-bar (paper eq. 12, eq. 17 with --widths) "
        "over the design's variables (the central sample point A, or a caged framework's "
        "cutting lines) with the adaptive genetic algorithm or CMA-ES.",
    )
    p.add_argument("source", metavar="PRESET_OR_PROJECT", help="a preset name or a project file")
    p.add_argument("--generations", type=int, default=50, help="generations (default 50)")
    p.add_argument("--population", type=int, default=50, help="individuals (default 50)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument(
        "--workers", type=int, default=None, help="evaluation processes (default: one per core)"
    )
    p.add_argument(
        "--scheduler", metavar="tcp://HOST:8786", default=None,
        help="evaluate on the running Dask cluster of this scheduler instead of local "
        "processes (same seed, same result; docs/cluster.md); a lost scheduler stops the run "
        "at its last checkpoint (default: studio-optimize.ckpt), which --resume continues "
        "anywhere")
    p.add_argument("--batch", type=int, default=None, metavar="N",
                   help="with --scheduler: designs per Dask task (default 2)")
    p.add_argument("--json", metavar="OUT", help="write the result here (- for stdout)")
    p.add_argument("--widths", action="store_true", help="also optimise the widths w1, w2")
    p.add_argument("--refine", action="store_true", help="polish the best by a local search")
    p.add_argument("--refine-budget", type=int, default=None, metavar="N",
                   help="evaluations of the local search (default 60)")
    p.add_argument("--refine-method", choices=("Nelder-Mead", "Powell"), default=None,
                   help="the local search (default Nelder-Mead)")
    add_profile_arguments(p, "central strategy: optimise the k controls of a width profile, "
                          "starting from the closed form ('moment', docs/width-profiles.md) or "
                          "these values; the start is one of the initial population")
    p.add_argument(
        "--method", choices=("aga", "cmaes"), default="aga",
        help="aga: the paper's adaptive GA (default); cmaes: CMA-ES, for many variables",
    )
    p.add_argument(
        "--restart-diversity", type=float, default=0.0, metavar="D",
        help="restart (keep the best, reseed the rest about it) when a generation's spread "
        "falls below D, a fraction of the box (e.g. 0.01; default 0: never)",
    )
    p.add_argument("--from-design", action="store_true",
                   help="the project's own design is one of the initial population (a run "
                   "then never ends worse than it)")
    p.add_argument("--cma-sigma", type=float, default=None, metavar="S",
                   help="CMA-ES's initial step, a fraction of the box (default 0.3)")
    p.add_argument("--save-best", metavar="PROJECT",
                   help="write the best design as a project file (studio solve PROJECT "
                   "re-solves it)")
    p.add_argument("--checkpoint", metavar="PATH", help="write a checkpoint every generation")
    p.add_argument("--resume", metavar="PATH", help="continue the run of this checkpoint")
    p.add_argument("--elements", type=int, default=None, help="beam elements per ribbon")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("-v", "--verbose", action="store_true", help="log every generation")


def _load_central():
    from studio.optimize import design_problem

    return design_problem


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class ProgressLine:
    """One progress line on a terminal (rewritten in place), one line per
    generation when the stream is a file or a pipe."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._width = 0

    @staticmethod
    def text(r) -> str:
        mean = "--" if not math.isfinite(r.mean_fitness) else f"{100 * r.mean_fitness:.2f} %"
        spread = r.diversity
        div = "--" if not math.isfinite(spread) else f"{spread:.3f}"
        return (
            f"generation {r.generation}/{r.generations}  best {100 * r.best_fitness:.3f} %  "
            f"mean {mean}  evals {r.evaluations}  failures {r.failures}  "
            f"diversity {div} ({r.distinct} distinct)  ETA {_duration(r.eta)}"
        )

    def __call__(self, report) -> None:
        line = self.text(report)
        if self.tty:
            pad = max(0, self._width - len(line))
            self.stream.write("\r" + line + " " * pad)
            self._width = len(line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


class _CancelOnInterrupt:
    """The first SIGINT asks the run to stop cleanly, a second aborts."""

    def __init__(self, state, stream: TextIO):
        self.state = state
        self.stream = stream
        self._previous = None

    def _handle(self, signum, frame) -> None:  # noqa: ARG002 - signal.signal calls it so
        if self.state.cancelled():
            raise KeyboardInterrupt
        self.state.request_cancel()
        self.stream.write("\nstudio optimize: stopping (Ctrl-C again to abort)\n")
        self.stream.flush()

    def __enter__(self):
        try:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        except ValueError:  # not the main thread: no signal handling there
            self._previous = None
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _settings(args: argparse.Namespace):
    from studio.optimize import AGASettings

    if args.resume is not None and not os.path.lexists(args.resume):
        raise UserError(f"no checkpoint at {args.resume}")
    if args.batch is not None and args.scheduler is None:
        raise UserError("--batch sets the designs per task of --scheduler")
    try:
        return AGASettings(
            scheduler=args.scheduler,
            batch=args.batch,
            population=args.population,
            generations=args.generations,
            seed=args.seed,
            workers=args.workers,
            # a resumed run keeps writing to the checkpoint it came from
            checkpoint=args.checkpoint or args.resume or _cluster_checkpoint(args),
            refine=args.refine,
            method=args.method,
            restart_diversity=args.restart_diversity,
            # a width profile's start (the closed form) is the reason to use one
            seed_start=bool(args.from_design or args.width_profile),
            **({} if args.cma_sigma is None else {"cma_sigma": args.cma_sigma}),
            **({} if args.refine_budget is None else {"refine_budget": args.refine_budget}),
            **({} if args.refine_method is None else {"refine_method": args.refine_method}),
        )
    except ValueError as exc:
        raise UserError(str(exc)) from None


#: where a cluster run keeps its checkpoint when --checkpoint names none
CLUSTER_CHECKPOINT = "studio-optimize.ckpt"


def _cluster_checkpoint(args: argparse.Namespace) -> str | None:
    """A run on a cluster always checkpoints: a scheduler that goes away must
    leave a run that --resume continues, also on this machine."""
    if args.scheduler is None:
        return None
    print(f"studio optimize: checkpoint {CLUSTER_CHECKPOINT} (--checkpoint to choose another)",
          file=sys.stderr)
    return CLUSTER_CHECKPOINT


def _profile_arg(args: argparse.Namespace):
    """--width-profile as "moment", a tuple of values or None (UserError if bad)."""
    spec = args.width_profile
    if args.profile_controls is not None and (spec or "").strip() != "moment":
        raise UserError("--profile-controls sets the control count of --width-profile moment")
    if spec is None:
        return None
    if args.widths:
        raise UserError("--width-profile and --widths are exclusive: --width-profile makes its "
                        "controls the width variables")
    if spec.strip() == "moment":
        return "moment"
    try:
        values = tuple(float(v) for v in spec.split(","))
    except ValueError:
        raise UserError(f"--width-profile must be 'moment' or numbers 'v0,v1,...', got "
                        f"{spec!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise UserError(f"--width-profile values must be finite, got {spec!r}")
    return values


def _summary(result) -> str:
    ev = result.best_evaluation
    e = ev.errors

    def pct(key):
        v = e.get(key)
        return "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.3f} %"

    lines = [
        f"best delta = {pct('delta')}  (delta_C {pct('delta_C')}, delta_e3 {pct('delta_e3')}, "
        f"delta_e1 {pct('delta_e1')}, delta_theta {pct('delta_theta')})",
        "variables: "
        + ", ".join(f"{n} = {v:.4f}" for n, v in zip(result.names, result.best_x, strict=True)),
        f"{result.evaluations} evaluations ({result.failures} failed) in "
        f"{_duration(result.wall_time)}, {result.generations_done} generations"
        + (" (cancelled)" if result.cancelled else ""),
    ]
    if result.refined is not None:
        r = result.refined
        lines.append(
            f"refinement ({r.method}, {r.evaluations} evaluations): {100 * r.before:.3f} % -> "
            f"{100 * r.after:.3f} %" + ("" if r.kept else " (not kept)")
        )
    return "\n".join(lines)


def result_document(result, args: argparse.Namespace, solve: dict | None, solve_error: str):
    """The JSON written by ``studio optimize``."""
    out = result.to_dict()
    out["problem"] = {
        "source": args.source,
        "widths": bool(args.widths),
        "elements": args.elements,
    }
    if args.width_profile is not None or args.min_width is not None:
        out["problem"].update(width_profile=args.width_profile,
                              profile_controls=args.profile_controls, min_width=args.min_width)
    out["solve"] = solve
    if solve_error:
        out["solve_error"] = solve_error
    return out


def run(args: argparse.Namespace) -> int:
    from studio.design.errors import DesignError
    from studio.optimize import RunState
    from studio.optimize import run as optimize

    central = _load_central()
    # a bad output path is refused now, not after the run it would lose
    check_output(args.json, "--json")
    check_output(args.checkpoint, "--checkpoint")
    if args.scheduler is not None and args.checkpoint is None and args.resume is None:
        check_output(CLUSTER_CHECKPOINT, "--checkpoint")
    check_output(args.save_best, "--save-best")
    settings = _settings(args)
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    elif settings.scheduler is not None:
        from studio.optimize.cluster import quiet_dask_logs

        quiet_dask_logs()
    try:
        problem = central.build_problem(
            args.source, args.widths, args.elements, width_profile=_profile_arg(args),
            controls=args.profile_controls, min_width=args.min_width)
    except DesignError as exc:
        raise UserError(str(exc)) from None

    progress = ProgressLine(sys.stderr)
    state = RunState(on_report=None if args.quiet else progress)
    from studio.optimize.cluster import ClusterError

    try:
        with _CancelOnInterrupt(state, sys.stderr):
            result = optimize(problem, settings, state, resume=args.resume)
    except ClusterError as exc:  # unreachable, lost, or a worker running other code
        raise UserError(str(exc)) from None
    except ValueError as exc:  # a checkpoint of another problem, or not a checkpoint
        msg = str(exc)
        if args.resume is not None and args.resume not in msg:
            msg = f"--resume {args.resume}: {msg}"
        raise UserError(msg) from None
    finally:
        progress.close()

    solve, solve_error = None, ""
    if result.best_evaluation.ok:
        try:
            solve = central.solve_document(problem, result.best_x)
        except Exception as exc:  # noqa: BLE001 - the result is still worth writing
            solve_error = f"{type(exc).__name__}: {exc}"
    else:
        solve_error = result.best_evaluation.message or "no successful design"

    print(_summary(result), file=sys.stderr if args.json == "-" else sys.stdout)
    if args.json is not None:
        write_json(args.json, result_document(result, args, solve, solve_error), "optimize")
    if args.save_best is not None and result.best_evaluation.ok:
        doc = central.best_document(problem, result.best_x)
        write_json(args.save_best, doc.to_dict(), "optimize", indent=2)
    return 130 if result.cancelled else 0
