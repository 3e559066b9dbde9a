"""A scripted drag in the real window (the live-solve process, real mouse
events on the layout view): shapes are drawn while dragging and no update
falls back to a cold solve for moves of at most 2 % of the surface size
(issue 14); and ``studio bench live`` measures the same in a studio of its own."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from studio.gui.live_bench import scripted_drag, warm_up


def _ready(w, qtbot, handle):
    qtbot.waitUntil(lambda: w._last_result is not None, timeout=180_000)
    qtbot.waitUntil(lambda: not w.live.busy, timeout=180_000)
    warm_up(w, handle)  # the warm start's kernels loaded in the live process
    assert w.undo_stack.count() == 1 and w.undo_stack.index() == 0


def _check(w, stats):
    assert stats.mouse_moves >= 5
    assert stats.updates_drawn >= 2, stats  # shapes drawn while the button was held
    assert stats.solve_errors == 0
    # every solved design of the drag is a short step (<= 2 %) from the one
    # solved before it, two when a request went stale behind a slow solve
    steps = 2 if stats.stale else 1
    assert stats.largest_move_mm <= steps * 0.02 * stats.surface_size_mm + 1e-9, stats
    assert stats.fallbacks == 0, stats  # ... and none was solved cold
    assert stats.cold_solves == 0, stats
    assert set(stats.latency_ms) == {"p50", "p90", "p99", "max"}
    assert 0.0 < stats.latency_ms["p50"] <= stats.latency_ms["p99"]
    assert w.undo_stack.index() == 1  # the drag is one undo step
    assert w.shown_document is w.state.document  # the released design is what is drawn


def test_a_scripted_drag_of_A_draws_shapes_and_never_solves_cold(make_window, qtbot):
    w = make_window("hemisphere", synchronous=False)
    _ready(w, qtbot, "A")
    before = w.state.document
    stats = scripted_drag(w, "A", seconds=2.0, amplitude=0.08)
    _check(w, stats)
    assert w.state.document != before


def test_a_scripted_drag_on_the_framework_never_solves_cold(make_window, qtbot):
    w = make_window("ellipsoid", synchronous=False)
    _ready(w, qtbot, "R2.B2")
    stats = scripted_drag(w, "R2.B2", seconds=2.0, amplitude=0.05)
    _check(w, stats)
    assert len(w._last_result.ribbons) == 8


def _studio(*args, env=None):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=900, env=env, check=False)


def test_bench_live_prints_rate_latency_and_fallbacks():
    if not os.environ.get("DISPLAY"):
        pytest.skip("needs the X display pytest-xvfb starts")
    proc = _studio("bench", "live", "--seconds", "1.5", "--json", "-")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["benchmark"] == "live" and out["preset"] == "hemisphere"
    assert out["handle"] == "A" and out["target_rate_per_s"] == 25.0
    assert out["updates_drawn"] >= 1 and out["rate_per_s"] > 0.0
    assert set(out["latency_ms"]) == {"p50", "p90", "p99", "max"}
    assert out["fallbacks"] == 0


def test_bench_live_without_a_display_or_xvfb_says_so_in_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["PATH"] = str(tmp_path)  # no Xvfb on it
    proc = _studio("bench", "live", env=env)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs an X display" in lines[0] and "Xvfb" in lines[0]


def test_bench_live_refuses_a_bad_rate_in_one_line():
    proc = _studio("bench", "live", "--hz", "0")
    assert proc.returncode == 2
    assert proc.stderr.strip() == "studio bench: --hz must be in [1, 240], got 0"
