"""The desktop bundle (packaging/): built by packaging/build-linux.sh, then run.

The bundle is the one ``STUDIO_BUNDLE`` names (scripts/run-tests.sh builds it
once before pytest) or, without it, one built here into a temporary folder.
The frozen executable is launched like a user would: under the X server of
the test session (pytest-xvfb), with ``gui hemisphere --screenshot`` for the
window, and ``optimize`` with two spawned worker processes for the GA.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]

ROOT = Path(__file__).resolve().parents[2]
NAME = "buckle-studio"
LAUNCH_TIMEOUT_S = 600  # a cold start compiles the numba kernels in the frozen app
#: VTK the bundle must not carry: the VTK-m/viskores accelerators and file
#: formats the studio never reads (what `vtkmodules.all` used to pull in)
UNWANTED_VTK = ("libviskores", "vtkAcceleratorsVTKm", "vtkIOExodus", "vtkIOCGNSReader",
                "vtkIOIOSS", "vtkIOHDF", "vtkDomainsChemistry", "vtkRenderingVR", "vtkWebCore")


@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> Path:
    """The bundle's folder (holding the ``buckle-studio`` executable)."""
    prebuilt = os.environ.get("STUDIO_BUNDLE")
    if prebuilt:
        app = Path(prebuilt)
        assert (app / NAME).is_file(), f"STUDIO_BUNDLE={prebuilt} holds no {NAME} executable"
        return app
    if not sys.platform.startswith("linux"):
        pytest.skip("builds the Linux bundle (packaging/README.md for Windows and macOS)")
    dist = tmp_path_factory.mktemp("bundle")
    env = dict(os.environ, BUNDLE_DIST=str(dist), BUNDLE_WORK=str(dist / "work"))
    done = subprocess.run(["bash", str(ROOT / "packaging" / "build-linux.sh")], cwd=ROOT,
                          env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, f"build-linux.sh failed:\n{done.stdout[-3000:]}\n" \
                                 f"{done.stderr[-6000:]}"
    print(done.stdout.strip().splitlines()[-1])
    return dist / NAME


def _env(tmp_path: Path, **extra: str) -> dict[str, str]:
    """The user's environment of a first launch: own config, data and caches."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "STUDIO_"))}
    env.update(QT_QPA_PLATFORM="xcb", XDG_CONFIG_HOME=str(tmp_path / "config"),
               XDG_DATA_HOME=str(tmp_path / "data"), XDG_CACHE_HOME=str(tmp_path / "cache"),
               HOME=str(tmp_path / "home"))
    env.update(extra)
    (tmp_path / "home").mkdir(exist_ok=True)
    return env


def _size_mb(folder: Path) -> float:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink()) \
        / 2**20


def test_bundle_holds_the_studio_its_resources_and_only_the_vtk_it_uses(bundle, tmp_path):
    internal = bundle / "_internal"
    names = [p.name for p in internal.rglob("*")]
    for unwanted in UNWANTED_VTK:
        hits = [n for n in names if unwanted in n]
        assert not hits, f"the bundle carries VTK it never uses: {hits[:5]}"
    for needed in ("vtkRenderingOpenGL2", "vtkInteractionStyle", "vtkRenderingFreeType"):
        assert any(n.startswith(needed + ".") for n in names), f"{needed} is missing"
    presets = sorted((internal / "resources" / "presets").glob("*.json"))
    assert len(presets) >= 10, f"{len(presets)} presets in the bundle"
    assert (internal / "resources" / "icons" / "studio.svg").is_file()
    assert (internal / "resources" / "docs" / "gui.md").is_file(), "no user guide for Help"
    size = _size_mb(bundle)
    vtk = _size_mb(internal / "vtkmodules")
    print(f"\nbundle {bundle}: {size:.0f} MB, of which vtkmodules {vtk:.0f} MB")
    assert size < 900, f"the bundle is {size:.0f} MB"

    # the presets come from the bundle's resources, whatever the working directory
    done = subprocess.run([str(bundle / NAME), "presets", "--names"], cwd=tmp_path,
                          env=_env(tmp_path), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert set(done.stdout.split()) == {p.stem for p in presets}, done.stdout
    # a refusal stays one line, no traceback, frozen or not
    done = subprocess.run([str(bundle / NAME), "solve", "no-such-preset"], cwd=tmp_path,
                          env=_env(tmp_path), capture_output=True, text=True, timeout=300)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and "no-such-preset" in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_desktop_entry_points_at_the_bundle_and_its_icon(bundle, tmp_path):
    data = tmp_path / "share"
    done = subprocess.run(["bash", str(bundle / "install-desktop-entry.sh")],
                          env=dict(os.environ, XDG_DATA_HOME=str(data)),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    entry = (data / "applications" / f"{NAME}.desktop").read_text(encoding="utf-8")
    fields = dict(line.split("=", 1) for line in entry.splitlines() if "=" in line)
    assert entry.startswith("[Desktop Entry]") and fields["Type"] == "Application"
    exe = fields["Exec"].split('"')[1]
    assert Path(exe) == (bundle / NAME).resolve() or Path(exe) == bundle / NAME, fields["Exec"]
    assert os.access(exe, os.X_OK) and fields["Exec"].endswith(" gui %f")
    icon = data / "icons" / "hicolor" / "scalable" / "apps" / f"{fields['Icon']}.svg"
    assert icon.is_file() and b"<svg" in icon.read_bytes()
    validate = shutil.which("desktop-file-validate")
    if validate:  # not installed everywhere; the fields above are checked regardless
        check = subprocess.run([validate, str(data / "applications" / f"{NAME}.desktop")],
                               capture_output=True, text=True)
        assert check.returncode == 0, check.stdout + check.stderr


def assembled_hemisphere(img: np.ndarray) -> str:
    """'' when the window's screenshot shows the assembled hemisphere, else why not.

    The assembled ribbons are drawn coloured by U1 (coolwarm: the dome's cap
    red, the feet blue) standing on their wedges (#c8a060, shaded): a red cap
    above a ring of wedges, both in the same column of the 3D view. A black
    or blank pane, or the target surface alone (a failed solve draws it
    translucent in viridis), has neither.
    """
    rgb = img[..., :3].astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    packed = (r << 16) | (g << 8) | b
    colours = len(np.unique(packed))
    if colours < 300:  # an X screen of 16 bits a pixel (pytest-xvfb) has ~1500 here
        return f"{colours} colours: a blank window"
    if (rgb.max(axis=2) < 30).mean() > 0.3:
        return "mostly black"
    if (rgb.min(axis=2) > 235).mean() < 0.1:
        return "no white 3D background"
    red = (r > 150) & (g < 90) & (b < 90)
    wedge = (r > g) & (g > b) & (r - b > 40) & (r > 60) & (r < 200)
    if red.mean() < 0.004 or wedge.mean() < 0.004:
        return f"no assembled ribbons: red cap {100 * red.mean():.2f} %, " \
               f"wedges {100 * wedge.mean():.2f} % of the window"
    ry, rx = (c.mean() for c in np.nonzero(red))
    wy, wx = (c.mean() for c in np.nonzero(wedge))
    if not ry < wy:
        return f"the red cap (row {ry:.0f}) is not above the wedges (row {wy:.0f})"
    if abs(rx - wx) > 0.1 * img.shape[1]:
        return f"the cap (column {rx:.0f}) and the wedges (column {wx:.0f}) are apart"
    return ""


def _read_png(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _launch_until_screenshot(bundle: Path, env: dict[str, str], shot: Path,
                             cwd: Path) -> tuple[float, str]:
    """(seconds from launch to the screenshot file, stderr) of a frozen ``gui --screenshot``.

    The window writes the file right after the first live result is drawn
    (plus a 150 ms settle), so its time is the start-up to the first shape.
    """
    start = time.monotonic()
    proc = subprocess.Popen([str(bundle / NAME), "gui", "hemisphere", "--screenshot", str(shot),
                             "--timeout", str(LAUNCH_TIMEOUT_S - 60)],
                            env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            stdin=subprocess.DEVNULL)
    first = None
    while proc.poll() is None and time.monotonic() - start < LAUNCH_TIMEOUT_S:
        if first is None and shot.exists():
            first = time.monotonic() - start
        time.sleep(0.05)
    if proc.poll() is None:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"the frozen window still runs after {LAUNCH_TIMEOUT_S} s: {err[-2000:]}")
    _, err = proc.communicate()
    assert proc.returncode == 0, f"exit {proc.returncode}: {err[-4000:]}"
    return (first if first is not None else time.monotonic() - start), err


def test_frozen_window_draws_the_assembled_hemisphere(bundle, tmp_path):
    if not os.environ.get("DISPLAY"):
        pytest.skip("launches the window: needs an X server (pytest-xvfb starts one)")
    env = _env(tmp_path)
    times = []
    caches = []
    # cold: the first launch compiles the numba kernels into their cache;
    # warm: a later one, from another folder, reads the same cache
    for run in ("cold", "warm"):
        shot = tmp_path / f"frozen-{run}.png"
        cwd = tmp_path / f"cwd-{run}"
        cwd.mkdir()
        seconds, err = _launch_until_screenshot(bundle, env, shot, cwd)
        assert "not assembled" not in err and "Traceback" not in err, err[-4000:]
        why = assembled_hemisphere(_read_png(shot))
        if why:
            artifacts = ROOT / "artifacts"
            artifacts.mkdir(exist_ok=True)
            shutil.copy(shot, artifacts / shot.name)
        assert not why, f"{run} start: the screenshot does not show the hemisphere: {why}"
        times.append(seconds)
        caches.append(sorted(str(p) for root in (bundle, tmp_path / "cache")
                             for p in root.rglob("*.nbi")))
        assert caches[-1], "no numba cache was written"
    # one index per kernel whatever the working directory (not one set per folder)
    assert caches[1] == caches[0], set(caches[1]) - set(caches[0])
    print(f"\nfrozen window, start-up to the first drawn shape: cold {times[0]:.1f} s, "
          f"warm {times[1]:.1f} s")


def test_assembled_hemisphere_tells_a_failed_solve_and_a_black_pane_apart():
    """The screenshot check is not blind: a window without ribbons fails it."""
    h, w = 600, 1000
    img = np.full((h, w, 3), 245, np.uint8)
    rng = np.random.default_rng(0)
    img[:, :250] = rng.integers(150, 230, (h, 250, 3))  # docks: many greys
    yy, xx = np.mgrid[0:h, 0:w]
    dome = ((xx - 600) ** 2 + (yy - 330) ** 2 < 150**2) & (yy < 330)
    viridis = np.array([70, 160, 130])
    img[dome] = viridis + rng.integers(-20, 20, (int(dome.sum()), 3))
    assert "no assembled ribbons" in assembled_hemisphere(img)
    ribbons = img.copy()
    cap = dome & (yy < 230)
    ribbons[cap] = [180, 30, 40]
    ribbons[(abs(xx - 600) < 150) & (yy > 330) & (yy < 350)] = [160, 120, 70]
    assert assembled_hemisphere(ribbons) == ""
    black = ribbons.copy()
    black[:, 250:] = 0
    assert assembled_hemisphere(black) != ""
    flipped = ribbons[::-1].copy()  # wedges above the cap: not the assembled dome
    assert "not above" in assembled_hemisphere(flipped)


def _optimize(cmd: list[str], out: Path, env: dict[str, str], cwd: Path) -> tuple[dict, float]:
    start = time.monotonic()
    done = subprocess.run([*cmd, "optimize", "hemisphere", "--population", "4",
                           "--generations", "1", "--workers", "2", "--seed", "3", "--quiet",
                           "--json", str(out)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=LAUNCH_TIMEOUT_S, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, f"{cmd[0]} optimize: exit {done.returncode}: {done.stderr[-4000:]}"
    return json.loads(out.read_text(encoding="utf-8")), time.monotonic() - start


def test_frozen_optimize_runs_a_generation_in_spawned_workers(bundle, tmp_path):
    """Two worker processes spawned from the frozen executable evaluate a
    generation: no evaluation is lost to a worker (one that re-entered the app
    as a second CLI would break the pool, and every design would be penalised
    as "the worker process died"), and the result is the source tree's, bit
    for bit."""
    frozen, frozen_s = _optimize([str(bundle / NAME)], tmp_path / "frozen.json",
                                 _env(tmp_path), tmp_path)
    assert frozen["generations_done"] == 1, frozen["generations_done"]
    assert frozen["evaluations"] >= 4 and frozen["settings"]["workers"] == 2
    # designs may fail as designs (a centroid line leaving D...); never as workers
    died = [m for m in frozen["failure_messages"] if "worker" in m]
    assert not died, died
    assert all(h["n_ok"] > 0 for h in frozen["history"]), frozen["history"]
    delta = frozen["best"]["evaluation"]
    assert np.isfinite(delta["fitness"]), delta
    source_env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path / "src-config"))
    source, source_s = _optimize([sys.executable, "-m", "studio"], tmp_path / "source.json",
                                 source_env, ROOT)
    assert frozen["best"]["x"] == source["best"]["x"]
    assert frozen["best"]["evaluation"]["fitness"] == source["best"]["evaluation"]["fitness"]
    assert [h["best"] for h in frozen["history"]] == [h["best"] for h in source["history"]]
    print(f"\noptimize 4 x 1, 2 workers: frozen {frozen_s:.1f} s, source tree {source_s:.1f} s")
