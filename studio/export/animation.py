"""The release path as an animation: GIF or MP4, rendered off-screen.

Each frame draws the whole design at one release fraction (a kept state of
:class:`studio.assembly.path_states.ReleasePath`, or the interpolation
between two) as strips of the ribbons' real widths, coloured by the strain
(%, the solver's per-element fibre strain, the larger of an element's two
neighbours at a node) or by the height of the sections' lowest points above
the substrate (mm), on one colour scale for the whole animation, from one
camera that frames the whole path. The fraction and the flags of the nearest
kept state are written on the frame.

pyvista renders off-screen (on a machine without a display VTK falls back to
EGL or OSMesa by itself); imageio writes the file: a GIF through pillow, an
MP4 through imageio-ffmpeg's ffmpeg (the gui extra installs both), as
pyvista's own movie writer does.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from studio.assembly.path_states import ReleasePath
from studio.geometry.errors import StudioInputError

COLOURS = ("strain", "height")
#: frames of an animation unless told (uniform in the release fraction)
FRAMES = 41


def node_values(state, colour: str) -> list[np.ndarray]:
    """Per ribbon, the value drawn at each node: strain in % (the larger of its
    elements') or the lowest point's height above the substrate in mm."""
    if colour == "height":
        return [np.asarray(h, dtype=float) for h in state.height]
    out = []
    for s in state.strain:
        s = 100.0 * np.asarray(s, dtype=float)
        out.append(np.maximum(np.concatenate([s[:1], s]), np.concatenate([s, s[-1:]])))
    return out


def colour_range(path: ReleasePath, colour: str) -> tuple[float, float]:
    """One scale for the whole path (strain %, height mm)."""
    if colour == "height":
        lo = float(min(h.min() for h in path.height))
        hi = float(max(h.max() for h in path.height))
    else:
        lo, hi = 0.0, 100.0 * float(max(s.max() for s in path.strain))
    return lo, hi if hi > lo else lo + 1e-9


def strip_polydata(state, widths, values: list[np.ndarray]):
    """The ribbons of one state (points, triads; widths mm) as one quad-strip
    PolyData carrying ``values`` per node."""
    import pyvista as pv

    pts, faces, vals = [], [], []
    off = 0
    for p, T, w, v in zip(state.points, state.triads, widths, values, strict=True):
        n = len(p)
        half = (0.5 * np.asarray(w, dtype=float))[:, None] * T[:, :, 1]
        side = np.empty((2 * n, 3))
        side[0::2] = p - half
        side[1::2] = p + half
        pts.append(side)
        vals.append(np.repeat(v, 2))
        i = off + 2 * np.arange(n - 1)
        faces.append(np.column_stack([np.full(n - 1, 4), i, i + 1, i + 3, i + 2]))
        off += 2 * n
    mesh = pv.PolyData(np.vstack(pts), np.vstack(faces).ravel())
    mesh.point_data["value"] = np.concatenate(vals)
    return mesh


def flag_text(path: ReleasePath, nearest: int) -> str:
    """The flags of a kept state in words ('' when none)."""
    parts = []
    if len(path.dips[nearest]):
        parts.append(f"{len(path.dips[nearest])} sections below the substrate "
                     f"(lowest {float(path.dips[nearest][:, 2].min()):.3f} mm)")
    if len(path.contacts[nearest]):
        pairs = {(int(a), int(b)) for a, _, b, _, _ in path.contacts[nearest]}
        parts.append("ribbons touching: " + ", ".join(f"{a + 1}-{b + 1}" for a, b in
                                                     sorted(pairs)))
    return "; ".join(parts)


def render_frames(path: ReleasePath, *, fractions=None, colour: str = "strain",
                  size: tuple[int, int] = (640, 480)):
    """Yield an RGB image (H, W, 3) uint8 per fraction (default FRAMES uniform)."""
    import pyvista as pv

    if colour not in COLOURS:
        raise StudioInputError(f"animation colour {colour!r} is not one of {', '.join(COLOURS)}")
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        # no X server: VTK tries X, logs a warning, then falls back to
        # EGL/OSMesa by itself; the warning is noise for a headless export
        pv.vtk_verbosity("off")
    fr = np.linspace(0.0, 1.0, FRAMES) if fractions is None else np.asarray(fractions, float)
    lo, hi = colour_range(path, colour)
    title = "strain (%)" if colour == "strain" else "height above substrate (mm)"
    # Any: pyvista's decorated methods (set_background, view_vector,
    # reset_camera) type as unbound wrappers to mypy
    plotter: Any = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        plotter.set_background("white")
        allp = np.vstack([p.reshape(-1, 3) for p in path.points])
        bounds = pv.PolyData(allp)
        # the camera frames the whole path (an invisible cloud of every state's nodes)
        plotter.add_mesh(bounds, opacity=0.0, render_points_as_spheres=False, point_size=1,
                         pickable=False)
        plotter.view_vector((1.0, -1.0, 0.8), viewup=(1.0, 0.0, 0.0))
        plotter.reset_camera()
        mesh = None
        text = None
        for f in fr:
            st = path.at(float(f))
            new = strip_polydata(st, path.width, node_values(st, colour))
            if mesh is None:
                mesh = new
                plotter.add_mesh(mesh, scalars="value", cmap="coolwarm", clim=(lo, hi),
                                 scalar_bar_args={"title": title, "vertical": True,
                                                  "fmt": "%.2f", "color": "black"})
            else:
                mesh.points[:] = new.points
                mesh.point_data["value"][:] = new.point_data["value"]
                mesh.Modified()
            if text is not None:
                plotter.remove_actor(text, render=False)
            flags = flag_text(path, st.nearest)
            text = plotter.add_text(f"release fraction {f:.3f}" + (f"\n{flags}" if flags else ""),
                                    position="upper_left", font_size=10, color="black")
            plotter.render()
            yield np.asarray(plotter.screenshot(return_img=True))[:, :, :3].copy()
    finally:
        plotter.close()


def write_animation(path: ReleasePath, out: str | os.PathLike, *, frames: int = FRAMES,
                    colour: str = "strain", fps: float = 10.0,
                    size: tuple[int, int] = (640, 480),
                    on_frame: Callable[[int, int], bool] | None = None) -> int:
    """Write the release as a GIF or MP4 (by the file's suffix); returns the
    frames written. ``frames`` uniform in the release fraction, ``fps`` frames
    per second; ``on_frame(done, total)`` after each frame, returning False
    cancels (the partial file is removed and 0 returned). One-line
    StudioInputError for a bad suffix, frame count or an unwritable file."""
    import imageio.v2 as imageio

    target = Path(out)
    kind = target.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise StudioInputError(f"animation file {str(target)!r} must end in .gif or .mp4")
    if frames < 2:
        raise StudioInputError(f"animation frames {frames} must be at least 2")
    if fps <= 0:
        raise StudioInputError(f"animation fps {fps:g} must be positive")
    fractions = np.linspace(0.0, 1.0, int(frames))
    # the video encoder wants sizes divisible by 16 (else it rescales, with a warning)
    w, h = (16 * max(1, round(size[0] / 16)), 16 * max(1, round(size[1] / 16)))
    try:
        if kind == ".gif":
            writer = imageio.get_writer(target, mode="I", duration=1000.0 / fps, loop=0)
        else:
            writer = imageio.get_writer(target, fps=fps, codec="libx264", quality=7,
                                        macro_block_size=16)
    except (OSError, ValueError) as exc:
        raise StudioInputError(f"cannot write the animation {str(target)!r}: {exc}") from None
    count = 0
    cancelled = False
    images = render_frames(path, fractions=fractions, colour=colour, size=(w, h))
    try:
        for img in images:
            writer.append_data(img)
            count += 1
            if on_frame is not None and on_frame(count, len(fractions)) is False:
                cancelled = True
                break
    finally:
        images.close()  # its off-screen plotter goes now, not when collected
        writer.close()
    if cancelled:
        target.unlink(missing_ok=True)
        return 0
    return count
