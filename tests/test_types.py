"""The type-checker ratchet: every package listed in pyproject's [tool.mypy]
``files`` type-checks clean (house issue: start with the nearly annotated
packages and widen)."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_ratchet_lists_packages_of_the_core():
    files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]["files"]
    assert files and all((ROOT / f).is_dir() for f in files)


def test_the_listed_packages_type_check_clean():
    run = subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
