"""The worker process of ``--baseline DIR`` (``studio bench solve|build``):
another checkout's code, started with DIR first on PYTHONPATH, answering one
JSON line per case asked on stdin, so its timings interleave with ours."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from studio.cli import UserError


class BaselineWorker:
    """A Python child in checkout ``root`` running ``argv`` (a script and its
    arguments); it prints ``{"ready": ...}`` first, then one JSON answer per
    case name written to it, and stops at an empty line."""

    def __init__(self, root: str, argv: list[str], stopped: str = ""):
        base = Path(root).resolve()
        env = dict(os.environ, PYTHONPATH=str(base))
        self._stopped = stopped
        self.proc = subprocess.Popen(
            [sys.executable, *argv], cwd=str(base), env=env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if "ready" not in self._read():
            raise UserError(f"--baseline: the worker in {root} did not start")

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            self.proc.wait()
            raise UserError(f"--baseline: the worker stopped (exit {self.proc.returncode})"
                            + self._stopped)
        return json.loads(line)

    def request(self, case: str) -> dict:
        """The worker's answer for ``case``."""
        self.proc.stdin.write(case + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        """Ask the worker to stop and wait for it."""
        if self.proc.poll() is None:
            self.proc.stdin.write("\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=60)
