"""Checkpoints are data, carry a format, version and problem fingerprint, and
every file --resume cannot continue is refused in one line."""

import json
import os
import pickle
import subprocess
import sys

import pytest
from aga_helpers import AnalyticWrapper, deterministic, small

from studio.cli import main
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.optimize import load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem
from studio.optimize.checkpoint import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    CheckpointError,
    check_problem,
    checkpoint_checksum,
    fingerprint,
    problem_identity,
)
from studio.optimize.design_problem import build_problem

TINY = ["--population", "2", "--workers", "1", "--elements", "10", "--quiet"]


@pytest.fixture
def ckpt(tmp_path, rastrigin):
    path = tmp_path / "run.ckpt"
    run(rastrigin, small(generations=2, checkpoint=str(path)))
    return path


def test_a_checkpoint_is_json_with_format_version_and_fingerprint(ckpt, rastrigin):
    data = json.loads(ckpt.read_text())
    assert data["format"] == CHECKPOINT_FORMAT and data["version"] == CHECKPOINT_VERSION
    assert data["problem"]["identity"] == json.loads(json.dumps(problem_identity(rastrigin)))
    assert data["problem"]["fingerprint"] == fingerprint(problem_identity(rastrigin))
    assert len(data["problem"]["fingerprint"]) == 64
    assert not ckpt.read_bytes().startswith(b"\x80")  # not a pickle


def test_resume_from_json_is_exact_with_failures_and_non_finite_errors(tmp_path):
    """Failed designs and NaN error values survive the round trip bit for bit."""
    problem = AnalyticProblem(n=2, fail_above=0.4)
    straight = run(problem, small(generations=5))
    path = tmp_path / "run.ckpt"
    run(problem, small(generations=2, checkpoint=str(path)))
    ck = load_checkpoint(path)
    assert ck.counters["failures"] > 0
    resumed = run(problem, small(generations=5), resume=str(path))
    assert deterministic(resumed.history) == deterministic(straight.history)
    assert resumed.failure_messages == straight.failure_messages
    assert resumed.best_x == straight.best_x


@pytest.mark.parametrize(
    "other, field",
    [
        (AnalyticProblem(n=3, kind="sphere"), "kind is 'sphere' here but 'rastrigin'"),
        (AnalyticProblem(n=3, kind="rastrigin", centre=(0.1, 0.2, 0.3)), "centre"),
        (AnalyticProblem(n=3, kind="rastrigin", penalty=5.0), "penalty"),
        (AnalyticProblem(n=3, kind="rastrigin", fail_above=0.9), "fail_above"),
        (AnalyticProblem(n=3, kind="rastrigin", high=2.0), "upper"),
        (AnalyticProblem(n=2, kind="rastrigin"), "names"),
    ],
)
def test_resume_refuses_a_problem_with_the_same_variables_but_another_fitness(
        ckpt, other, field):
    with pytest.raises(CheckpointError, match="checkpoint is for another problem") as err:
        run(other, small(generations=3), resume=str(ckpt))
    assert field in str(err.value)
    assert "\n" not in str(err.value)


def _project(tmp_path, name="p.json", **over):
    design = CentralDesign(surface="hemisphere", elements=10, **over)
    path = tmp_path / name
    path.write_text(DesignDocument(design=design).to_json())
    return str(path)


def test_the_central_problem_identity_covers_every_fitness_setting(tmp_path):
    base = build_problem("hemisphere", elements=10)
    same = build_problem(_project(tmp_path), elements=10)
    moved = build_problem(_project(tmp_path, "q.json", points=((3.0, -12.0),)), elements=10)
    # the sample point is the variable: its start value is not part of the problem
    for p in (same, moved):
        assert fingerprint(problem_identity(p)) == fingerprint(problem_identity(base))
    cases = {
        "surface is 'paraboloid'": build_problem("paraboloid", elements=10),
        "mesh.elements is 12": build_problem("hemisphere", elements=12),
        "strategy.widths is 'variables' here but None": build_problem("hemisphere", True, 10),
        "strategy.thickness": build_problem(_project(tmp_path, "t.json", thickness=0.05), None),
        "strategy.n_ribbons": build_problem(_project(tmp_path, "n.json", n_ribbons=6), None),
        "strategy.central_fraction": build_problem(
            _project(tmp_path, "a.json", central_fraction=0.1), None),
        "strategy.widths": build_problem(_project(tmp_path, "w.json", widths=(0.5, 0.6)), None),
        "strategy.release": build_problem(_project(tmp_path, "r.json", release="frame"), None),
    }
    base_id = problem_identity(base)

    class Stored:
        problem = base_id
        fingerprint = fingerprint(base_id)

    for expect, problem in cases.items():
        with pytest.raises(CheckpointError, match="checkpoint is for another problem") as err:
            check_problem(Stored, problem)
        assert expect in str(err.value), (expect, str(err.value))


def test_weights_and_material_are_part_of_the_problem(tmp_path):
    base = build_problem("hemisphere", elements=10)
    data = DesignDocument(design=CentralDesign(surface="hemisphere", elements=10)).to_dict()
    data["material"]["E"] = 3000.0
    data["weights"] = {"w_C": 1.0, "w_e3": 0.0, "w_e1": 0.0}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    other = problem_identity(build_problem(str(path)))

    class Stored:
        problem = problem_identity(base)
        fingerprint = fingerprint(problem)

    with pytest.raises(CheckpointError) as err:
        check_problem(Stored, build_problem(str(path)))
    msg = str(err.value)
    assert "material.E is 3000.0 here but 2500.0" in msg and "weights.w_C" in msg
    assert other["problem"]["weights"]["w_C"] == 1.0


# -- files --resume cannot continue ----------------------------------------------------


class _RunsCode:
    """A pickle that would create a file when unpickled."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _hostile(path, kind, good: bytes):
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "blank":
        path.write_bytes(b"\n  \n")
    elif kind == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif kind == "one-byte-short":
        path.write_bytes(good.rstrip()[:-1])
    elif kind == "pickle":
        path.write_bytes(pickle.dumps(_RunsCode(str(path) + ".ran")))
    elif kind == "foreign-json":
        path.write_text(DesignDocument(design=CentralDesign()).to_json())
    elif kind == "json-list":
        path.write_text("[1, 2, 3]")
    elif kind == "binary":
        path.write_bytes(bytes(range(256)))
    elif kind == "utf16":
        path.write_bytes(b"\xff\xfe" + good.decode().encode("utf-16-le"))
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    else:  # edits of a good checkpoint's data
        data = json.loads(good)
        if kind == "newer":
            data["version"] = CHECKPOINT_VERSION + 1
        elif kind == "older":
            data["version"] = 1
        elif kind == "version-text":
            data["version"] = "2"
        elif kind == "edited-identity":
            data["problem"]["identity"]["penalty"] = 1.0
        elif kind == "short-individual":
            data["population"][0]["x"] = data["population"][0]["x"][:1]
        elif kind == "text-gene":
            data["population"][1]["x"][0] = "0.5"
        elif kind == "no-cache":
            data["cache"] = []
        elif kind == "rng":
            data["rng_state"] = [3, [1, 2, 3], None]
        elif kind == "bad-settings":
            data["settings"]["population"] = 1
        elif kind == "history":
            data["history"][0] = {"generation": 0}
        elif kind == "missing-field":
            del data["hall_of_fame"]
        elif kind == "bool-generation":
            data["generation"] = True
        if kind == "edited-fitness":
            data["population"][0]["fitness"] = [0.0]  # the checksum is left as it was
        elif kind == "no-checksum":
            del data["checksum"]
        elif kind != "edited-identity":
            # a consistent file from another writer: its fields are checked one by one
            data["checksum"] = checkpoint_checksum(data)
        path.write_text(json.dumps(data))
    return path


KINDS = {
    "empty": "the file is empty",
    "blank": "the file is empty",
    "truncated": "not a studio optimizer checkpoint (",
    "one-byte-short": "truncated or damaged?",
    "pickle": "it is a pickle",
    "foreign-json": "format 'buckle-studio-project', expected 'buckle-studio-checkpoint'",
    "json-list": "not a studio optimizer checkpoint (format 'list'",
    "binary": "is not UTF-8 text",
    "utf16": "UTF-16",
    "fifo": "is a FIFO (named pipe), not a regular file",
    "folder": "is a folder, not a regular file",
    "newer": f"version {CHECKPOINT_VERSION + 1} is newer than this studio reads",
    "older": "version 1 is an older format",
    "version-text": "version must be an integer",
    "edited-identity": "problem.fingerprint does not match its problem",
    "short-individual": "population[0].x must be a list of 3 numbers",
    "text-gene": "population[1].x[0] must be a number",
    "no-cache": "cache lacks the evaluation of individual",
    "rng": "rng_state is not a random.Random state",
    "bad-settings": "settings are not AGA settings (population must be at least 2)",
    "history": "history[0] is not a generation record",
    "missing-field": "hall_of_fame is missing",
    "bool-generation": "generation has the wrong type (bool)",
    "edited-fitness": "checksum does not match its contents (edited or corrupted)",
    "no-checksum": "checksum is missing",
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_file_resume_cannot_continue_is_one_clear_error(tmp_path, ckpt, rastrigin, kind):
    path = _hostile(tmp_path / "bad.ckpt", kind, ckpt.read_bytes())
    with pytest.raises(CheckpointError) as err:
        run(rastrigin, small(generations=3), resume=str(path))
    msg = str(err.value)
    assert KINDS[kind] in msg and "\n" not in msg
    assert str(path) in msg
    assert not os.path.exists(str(path) + ".ran")  # no code from the file ran


# -- through the command line ------------------------------------------------------------


@pytest.fixture(scope="module")
def hemisphere_ckpt(tmp_path_factory):
    path = tmp_path_factory.mktemp("ck") / "hemi.ckpt"
    assert main(["optimize", "hemisphere", "--generations", "0", *TINY,
                 "--checkpoint", str(path)]) == 0
    return path


def _refused(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["paraboloid", *TINY], "surface is 'paraboloid' here but 'hemisphere' in the checkpoint"),
        (["hemisphere", *TINY, "--elements", "11"], "mesh.elements is 11 here but 10"),
        (["hemisphere", *TINY, "--widths"], "strategy.widths is 'variables' here but None"),
        (["sinusoid", *TINY], "surface is 'sinusoid'"),
    ],
)
def test_cli_refuses_the_checkpoint_of_another_problem(capsys, hemisphere_ckpt, argv, expect):
    line = _refused(capsys, ["optimize", *argv, "--generations", "1",
                             "--resume", str(hemisphere_ckpt)])
    assert line.startswith(f"studio optimize: --resume {hemisphere_ckpt}: checkpoint is for "
                           "another problem")
    assert expect in line


def test_cli_resumes_the_same_problem_given_as_a_project_file(tmp_path, capsys,
                                                             hemisphere_ckpt):
    path = tmp_path / "resume.ckpt"
    path.write_bytes(hemisphere_ckpt.read_bytes())
    project = _project(tmp_path)
    assert main(["optimize", project, *TINY, "--generations", "1",
                 "--resume", str(path)]) == 0
    assert load_checkpoint(path).generation == 1


@pytest.mark.parametrize("kind", ["empty", "truncated", "pickle", "foreign-json", "newer",
                                  "fifo", "binary"])
def test_cli_refuses_files_that_are_not_checkpoints(tmp_path, capsys, hemisphere_ckpt, kind):
    path = _hostile(tmp_path / "bad.ckpt", kind, hemisphere_ckpt.read_bytes())
    line = _refused(capsys, ["optimize", "hemisphere", *TINY, "--resume", str(path)])
    assert line.startswith("studio optimize: ") and KINDS[kind] in line


def test_loading_a_checkpoint_never_imports_pickle_machinery_for_the_file(ckpt):
    """The reader parses JSON only: a pickle of the checkpoint's own name fails."""
    code = (
        "import sys, pickle\n"
        "calls = []\n"
        "pickle.load = pickle.loads = lambda *a, **k: calls.append(1)\n"
        "from studio.optimize import load_checkpoint\n"
        f"ck = load_checkpoint({str(ckpt)!r})\n"
        "print(ck.generation, len(calls))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.split() == ["2", "0"]


class _OddExtra(AnalyticWrapper):
    """A problem whose evaluations carry an object JSON cannot hold in ``extra``."""

    def extra(self, ev) -> dict:
        return {"when": complex(1, 2)}


def test_an_unserialisable_extra_does_not_stop_the_run(tmp_path):
    problem = _OddExtra()
    straight = run(problem, small(generations=3))
    path = tmp_path / "odd.ckpt"
    run(problem, small(generations=1, checkpoint=str(path)))
    ck = load_checkpoint(path)
    assert next(iter(ck.cache.values())).extra == {"when": "(1+2j)"}
    resumed = run(problem, small(generations=3), resume=str(path))
    assert deterministic(resumed.history) == deterministic(straight.history)
