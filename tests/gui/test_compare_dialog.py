"""File ▸ Compare with scan: the shown design solved and compared with a scan
in a worker, the figures in the dialog, the scan drawn in the 3D view coloured
by distance (to the design, then to the target), a bad scan refused in one
line, and the points gone when the dialog closes."""

from __future__ import annotations

import trimesh

from studio.assembly.compare import ribbon_triangles
from studio.assembly.report import solve_document
from studio.assembly.simulate import simulate
from studio.design.surfaces import resolve_surface
from studio.gui.compare_dialog import ACTOR_NAME


def _scan_of(document, path):
    surface = resolve_surface(document.design.surface)
    solved = solve_document(document, simulate(document, surface=surface), surface)
    mesh = trimesh.Trimesh(**trimesh.triangles.to_kwargs(ribbon_triangles(solved)))
    motion = trimesh.transformations.rotation_matrix(0.2, [0.0, 0.3, 1.0])
    motion[:3, 3] = [1.0, 2.0, -3.0]
    mesh.apply_transform(motion)
    mesh.export(path)


def _run(dialog, qtbot, path):
    dialog.path_edit.setText(str(path))
    with qtbot.waitSignal(dialog.computed, timeout=120_000) as sig:
        dialog.compare_button.click()
    return sig.args[0]


def test_compare_with_scan_colours_the_scan_by_distance(make_window, qtbot, tmp_path):
    w = make_window("hemisphere")
    scan = tmp_path / "built.stl"
    _scan_of(w.shown_document, scan)
    assert w.compare_action.text() == "&Compare with scan…"
    w.compare_action.trigger()
    dialog = w.compare_dialog
    assert dialog.isVisible()

    outcome = _run(dialog, qtbot, scan)
    assert outcome.ok and outcome.result[0] == "ok", outcome
    text = dialog.figures.text()
    assert "to the design: RMS" in text and "delta_C from the scan" in text
    assert abs(dialog.result.alignment.angle - 0.2) < 1e-4

    plotter = w.view3d.plotter
    actor = plotter.actors[ACTOR_NAME]
    drawn = actor.GetMapper().GetInput()
    assert drawn.GetNumberOfPoints() == len(dialog.result.points)
    lo, hi = actor.GetMapper().GetInput().GetPointData().GetScalars().GetRange()
    assert hi < 1e-5  # the scan is the design: every distance ~ 0
    # to the target surface the same points are a few tenths of a mm off
    dialog.colour.setCurrentIndex(1)
    lo, hi = plotter.actors[ACTOR_NAME].GetMapper().GetInput().GetPointData() \
        .GetScalars().GetRange()
    assert hi > 0.1
    assert "distance to the target (mm)" in plotter.scalar_bars

    bad = tmp_path / "empty.xyz"
    bad.write_text("")
    outcome = _run(dialog, qtbot, bad)
    assert dialog.figures.text().startswith("refused: scan ")
    assert "\n" not in dialog.figures.text() and "Traceback" not in dialog.figures.text()
    assert ACTOR_NAME not in plotter.actors  # no colours left without their figures

    outcome = _run(dialog, qtbot, scan)
    assert ACTOR_NAME in plotter.actors

    dialog.close()
    assert ACTOR_NAME not in plotter.actors
    assert not any(t in plotter.scalar_bars for t in ("distance to the design (mm)",
                                                      "distance to the target (mm)"))


def test_closing_the_window_mid_comparison_waits_for_the_worker(make_window, qtbot, tmp_path):
    w = make_window("hemisphere")
    scan = tmp_path / "built.stl"
    _scan_of(w.shown_document, scan)
    w.compare_action.trigger()
    dialog = w.compare_dialog
    dialog.path_edit.setText(str(scan))
    dialog.compare_button.click()
    assert dialog._thread is not None and dialog._thread.isRunning()
    w.close()  # the fixture's teardown checks that no thread or VTK object is left
    assert dialog._thread is None and not dialog.isVisible()
