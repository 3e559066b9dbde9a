"""``studio bench live``: a scripted drag in the real studio, measured.

The headless CLI imports no Qt, so the drag runs in a child Python
(``python -m studio.gui.live_bench``): the real MainWindow, its layout view
and the live-solve worker process, driven by QMouseEvents at 60 Hz along a
figure-of-eight about a sample point (A of the hemisphere, R2.B2 of the
8-ribbon ellipsoid framework). It prints the update rate (shapes drawn per
second while the button is held), the latency percentiles from a mouse move
to the first shape drawn after it, and the fallbacks (cold solves although
the last solution was there to start from). With no X display it starts an
Xvfb of its own (and stops it), or says it needs one.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import shutil
import subprocess
import sys
import time

from studio.cli import UserError, write_json

PRESETS = ("hemisphere", "ellipsoid")
#: updates drawn per second while dragging: issue 14 (hemisphere), issue 11 (framework)
TARGETS = {"hemisphere": 25.0, "ellipsoid": 10.0}
XVFB_START_S = 30.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=PRESETS, default="hemisphere",
                   help="hemisphere (central, one solved ribbon; default) or ellipsoid (the "
                        "8-ribbon caged framework of eq. 22)")
    p.add_argument("--handle", help="the handle dragged (default A; R2.B2 on the framework)")
    p.add_argument("--seconds", type=float, default=3.0,
                   help="how long the button is held (default 3 s)")
    p.add_argument("--hz", type=float, default=60.0, help="mouse moves per second (default 60)")
    p.add_argument("--amplitude", type=float, default=0.06,
                   help="half-size of the figure-of-eight as a fraction of the surface size "
                        "(half the domain's largest extent; default 0.06)")
    p.add_argument("--timeout", type=float, default=900.0,
                   help="give up after this many seconds (default 900)")
    p.add_argument("--json", metavar="OUT", help="write the figures here (- for stdout)")


def _start_xvfb() -> tuple[subprocess.Popen, str]:
    """An Xvfb on a free display (it picks the number and writes it to a pipe)."""
    exe = shutil.which("Xvfb")
    if exe is None:
        raise UserError("studio bench live needs an X display: DISPLAY is not set and Xvfb "
                        "is not installed (install it, e.g. apt install xvfb, or run under "
                        "xvfb-run)")
    r, w = os.pipe()
    try:
        proc = subprocess.Popen(
            [exe, "-displayfd", str(w), "-screen", "0", "1920x1080x24", "-nolisten", "tcp"],
            pass_fds=(w,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True)
    finally:
        os.close(w)
    number = b""
    deadline = time.monotonic() + XVFB_START_S
    try:
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            ready, _, _ = select.select([r], [], [], 0.5)
            if ready:
                chunk = os.read(r, 16)
                if not chunk:
                    break
                number += chunk
    finally:
        os.close(r)
    if not number.strip().isdigit():
        _stop(proc)
        raise UserError(f"studio bench live: Xvfb did not start in {XVFB_START_S:.0f} s "
                        "(no display number)")
    return proc, f":{int(number)}"


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def measure(args: argparse.Namespace) -> dict:
    """Run the drag in a child Python on a display; returns its figures."""
    for name, lo, hi in (("seconds", 0.2, 120.0), ("hz", 1.0, 240.0),
                         ("amplitude", 1e-3, 0.3), ("timeout", 10.0, 7200.0)):
        v = getattr(args, name)
        if not lo <= v <= hi:
            raise UserError(f"--{name} must be in [{lo:g}, {hi:g}], got {v:g}")
    env = dict(os.environ)
    xvfb = None
    cmd = [sys.executable, "-m", "studio.gui.live_bench", "--preset", args.preset,
           "--seconds", str(args.seconds), "--hz", str(args.hz),
           "--amplitude", str(args.amplitude)]
    if args.handle:
        cmd += ["--handle", args.handle]
    try:
        if not env.get("DISPLAY"):
            xvfb, env["DISPLAY"] = _start_xvfb()
            env["QT_QPA_PLATFORM"] = "xcb"  # the display just started is an X one
        try:
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True,
                                  timeout=args.timeout, check=False)
        except subprocess.TimeoutExpired as exc:
            raise UserError(f"studio bench live: the drag did not finish in "
                            f"{args.timeout:g} s (--timeout)") from exc
    finally:
        _stop(xvfb)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    out = json.loads(lines[-1]) if lines else {}
    if "error" in out:
        raise UserError(f"studio bench live: {out['error']}")
    if proc.returncode != 0 or not out:
        err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        last = err[-1].strip() if err else f"exit status {proc.returncode}"
        if "No module named" in last and ("PySide6" in last or "pyvista" in last):
            raise UserError(f"studio bench live needs the [gui] extra: {last}")
        raise UserError(f"studio bench live: the studio's drag failed: {last}")
    out["benchmark"] = "live"
    out["target_rate_per_s"] = TARGETS.get(args.preset)
    out["hz"] = args.hz
    out["amplitude"] = args.amplitude
    return out


def _print(out: dict) -> None:
    size = out["surface_size_mm"]
    target = out.get("target_rate_per_s")
    flag = "" if target is None else (
        f" (target >= {target:g}: {'ok' if out['rate_per_s'] >= target else 'under target'})")
    lat = out.get("latency_ms") or {}
    print(f"studio bench live: {out['preset']}, handle {out['handle']} dragged "
          f"{out['seconds']:.1f} s at {out['hz']:g} Hz along a figure-of-eight of "
          f"+-{100 * out['amplitude']:g} % of {size:.3g} mm")
    print(f"  update rate   {out['rate_per_s']:.1f} /s{flag}: {out['updates_drawn']} shapes "
          f"drawn for {out['mouse_moves']} mouse moves")
    if lat:
        print(f"  latency       p50 {lat['p50']:.0f} ms, p90 {lat['p90']:.0f} ms, p99 "
              f"{lat['p99']:.0f} ms, max {lat['max']:.0f} ms (mouse move to the first shape "
              "drawn after it)")
    print(f"  fallbacks     {out['fallbacks']} cold solves of {out['computed']} computed "
          f"({out['cold_solves']} with no start, {out['substeps']} sub-steps, "
          f"{out['solve_errors']} failures, {out['stale']} stale requests dropped); largest "
          f"step between solved designs {out['largest_move_mm']:.3g} mm "
          f"({100 * out['largest_move_mm'] / size:.2g} % of the size)")
    print(f"  live process  median {out['child_solve_ms_median']:.0f} ms per update "
          f"({out['child_cpu_ms_median']:.0f} ms CPU); the window's process "
          f"{out['gui_cpu_ms_per_update']:.0f} ms CPU per shape drawn; first shape "
          f"{out['first_shape_s']:.1f} s after the window was shown")
    print(f"  machine       load average {out['load_average']:.1f} on {os.cpu_count()} cores "
          "(other work slows both processes)")


def run(args: argparse.Namespace) -> int:
    out = measure(args)
    if args.json is None:
        _print(out)
        return 0
    write_json(args.json, out, "bench", indent=1)
    if args.json != "-":
        _print(out)
    return 0
