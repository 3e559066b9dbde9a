"""The studio on caged frameworks (Sec. 2.5.2): gallery, layout handles, live
solve, errors of every ribbon, optimization; with real widgets and solves."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest
from gui_helpers import double_click_preset, drag, save_shot
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QFileDialog

from studio import workspace


def _on_rim(doc, yz) -> float:
    """Distance (mm) of ``yz`` from the boundary point of D on its ray from O."""
    snap = workspace.rim_snap(workspace.surface_of(doc))
    y, z = snap(*yz)
    return math.hypot(y - yz[0], z - yz[1])


def _top_handle(lv, name) -> int:
    """The handle the mouse takes at handle ``name``'s place: neighbouring
    ribbons' default cutting lines lie on one ray, so their points coincide."""
    from studio.gui.layout_view import Handle

    at = lv.handle_view_pos([h.name for h in lv.handles].index(name))
    return next(item.index for item in lv.items(at) if isinstance(item, Handle))


def test_gallery_offers_the_caged_presets_and_the_sliced_ones(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    qtbot.waitUntil(lambda: not panel.thumb_timer.isActive(), timeout=60_000)
    for name in ("ellipsoid", "ellipsoid-printed", "caged-23", "caged-24"):
        assert panel.designable(name), name
        assert "(not yet)" not in panel.preset_item(name).text()
    # the sliced strategy (Sec. 3) designs the arch and eqs. 26, 27 (on its
    # plane x = 0.5), 28, and eq. 29 along its rings
    for name in ("arch", "general-26", "general-27", "general-28", "general-29"):
        assert panel.designable(name), name


def test_ellipsoid_from_the_gallery_is_a_caged_framework_with_every_handle(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    double_click_preset(qtbot, w.surface_panel, "ellipsoid")
    doc = w.state.document
    assert workspace.surface_key(doc) == "ellipsoid" and workspace.strategy_name(doc) == "caged"
    assert "not designable" not in w.surface_panel.gallery_message.text()
    lv = w.layout_view
    names = [h.name for h in lv.handles]
    # O plus A, B, C, D of the two cutting lines of each of the 8 ribbons
    assert len(names) == 1 + 8 * 2 * 4
    assert {n.split(".")[0] for n in names if n != "O"} == {f"R{i}" for i in range(1, 9)}
    ends = [h for h in lv.handles if h.kind == "end"]
    assert len(ends) == 32 and all(h.movable for h in ends)
    for h in ends:  # drawn where the design has them: on the boundary of D
        assert _on_rim(doc, h.yz) < 1e-6, h.name
    # geometry only (no solve asked for): 8 centroid lines, 16 cutting lines drawn
    assert len(lv._line_items) == 8 and len(lv._cut_items) == 16


def test_dragging_an_end_handle_keeps_it_on_the_boundary_and_moves_its_partners(
        make_window, qtbot):
    w = make_window("ellipsoid", solve=False)
    lv = w.layout_view
    before_doc = w.state.document
    pts = workspace.sample_points(before_doc)
    i = _top_handle(lv, "R2.A1")
    partners = pts.partners[i]
    assert len(partners) == 3  # the ellipsoid's two mirrors: an orbit of four ends
    start = lv.handle_view_pos(i)
    moved_during = []
    drag(lv.viewport(), start, start + QPoint(25, 12), steps=6,
         on_step=lambda _s: moved_during.append([lv.handles[j].yz for j in partners]))
    doc = w.state.document
    after = workspace.sample_points(doc)
    assert after.names == pts.names
    assert math.dist(after.points[i], pts.points[i]) > 0.5  # it moved by some mm
    assert _on_rim(doc, after.points[i]) < 1e-6  # and stayed on the boundary
    assert _on_rim(doc, lv.handles[i].yz) < 1e-6  # the handle too, not the mouse
    for j in partners:  # the mirror images moved with it, also on the boundary
        assert math.dist(after.points[j], pts.points[j]) > 0.5
        assert _on_rim(doc, after.points[j]) < 1e-6
        np.testing.assert_allclose(lv.handles[j].yz, after.points[j], atol=1e-6)
    # the partners followed while the mouse was still down, not only on release
    assert moved_during and not np.allclose(moved_during[-1],
                                            [pts.points[j] for j in partners])
    # mirrors: the partner images of the dragged point through y and z about O
    c = np.asarray(workspace.surface_of(doc).domain.center, dtype=float)
    y, z = after.points[i] - c
    images = {(round(a, 6), round(b, 6)) for a, b in (after.points[list(partners)] - c)}
    assert images == {(round(-y, 6), round(z, 6)), (round(y, 6), round(-z, 6)),
                      (round(-y, 6), round(-z, 6))}
    others = [k for k in range(len(pts.names)) if k not in (i, *partners)]
    np.testing.assert_allclose(after.points[others], pts.points[others], atol=1e-9)
    # one undo step puts all of them back
    w.undo_action.trigger()
    assert w.state.document == before_doc
    np.testing.assert_allclose([h.yz for h in lv.handles], pts.points, atol=1e-6)


def test_dragging_an_inner_handle_moves_it_freely_and_its_partners(make_window, qtbot):
    w = make_window("ellipsoid", solve=False)
    lv = w.layout_view
    pts = workspace.sample_points(w.state.document)
    i = _top_handle(lv, "R3.B1")
    start = lv.handle_view_pos(i)
    drag(lv.viewport(), start, start + QPoint(8, -6), steps=4)
    after = workspace.sample_points(w.state.document)
    assert math.dist(after.points[i], pts.points[i]) > 0.2
    assert _on_rim(w.state.document, after.points[i]) > 1.0  # inside, not pulled to the rim
    for j in pts.partners[i]:
        assert math.dist(after.points[j], pts.points[j]) > 0.2


def test_the_framework_solves_live_and_the_errors_dock_lists_every_ribbon(make_window):
    w = make_window("ellipsoid")
    result = w._last_result
    assert result is not None and result.solved and not result.solve_error, (
        result.solve_error if result else None)
    assert len(result.ribbons) == 8  # the 3D view gets every ribbon
    assert w.view3d.drawn_ribbon_points() is not None
    assert w.readout.labels["delta"].text().endswith("%")
    rows = w.readout.ribbon_rows()
    assert [r[0] for r in rows] == [f"R{i}" for i in range(1, 9)]
    assert w.readout.ribbon_table.isVisible()
    per = np.array([float(r[1]) for r in rows])  # δ̄ of each ribbon, %
    mean = float(w.readout.labels["delta"].text().split()[0])
    assert abs(per.mean() - mean) < 0.01  # eq. 21: the δ̄ shown is their mean
    np.testing.assert_allclose(per, [100 * e["delta"] for e in result.ribbon_errors], atol=0.005)
    save_shot(w, "caged_ellipsoid_solved")


def test_the_central_errors_dock_has_no_per_ribbon_table(make_window):
    w = make_window("hemisphere")
    assert w.readout.labels["delta"].text().endswith("%")
    assert w.readout.ribbon_rows() == [] and not w.readout.ribbon_table.isVisible()


def test_a_typed_surface_that_is_not_of_revolution_gets_a_caged_design(make_window):
    w = make_window("hemisphere", solve=False)
    surface = workspace.typed_surface("implicit", {"F": "x^2/1.5^2 + y^2 + z^2/0.8^2 - 20^2",
                                              "side": "x > 0"})
    assert workspace.design_problem(surface, 8) is None
    w.set_surface(surface, "typed surface")
    doc = w.state.document
    assert workspace.strategy_name(doc) == "caged"
    assert "cannot be designed" not in w.surface_panel.gallery_message.text()
    assert len(w.layout_view.handles) == 65
    assert not w.readout.failed or "design failed" not in w.readout.failure_message


def test_best_variables_of_a_caged_problem_map_back_to_a_design(make_window):
    """with_best/best_lines go through the strategy (design_at), not sample point A."""
    doc = workspace.preset_document("ellipsoid")
    problem = workspace.build_problem(doc, width_variables=True)
    x = np.array(problem.start, dtype=float)
    # one end's variable (A or D: its place along the boundary), a small move
    k = next(i for i, n in enumerate(problem.names) if n.split(".")[1][0] in "AD")
    x[k] = x[k] + 0.02 * (problem.upper[k] - problem.lower[k])
    best = workspace.with_best(doc, problem.describe(x), tuple(x))
    np.testing.assert_allclose(workspace.build_problem(best, True).start, x, atol=1e-9)
    assert best.design.widths is not None
    lines = workspace.best_lines(doc, problem.describe(x), tuple(x))
    assert len(lines) == 8
    # variables of another layout are refused in one line naming the mismatch
    try:
        workspace.with_best(doc, {}, (1.0, 2.0))
    except workspace.DesignProblem as exc:
        assert "2 variables" in str(exc) and "\n" not in str(exc)
    else:
        raise AssertionError("two variables were put into a caged design")


def test_the_optimize_panel_runs_a_caged_problem_and_applies_its_best(make_window, qtbot):
    w = make_window("ellipsoid", solve=False)
    # a coarse mesh keeps the run's framework solves cheap (an undoable settings change)
    w.apply_settings(replace(workspace.settings_of(w.state.document), elements=32))
    panel = w.optimize_panel
    panel.population.setValue(2)
    panel.generations.setValue(1)
    panel.workers.setValue(1)
    panel.seed.setValue(5)
    reports = []
    panel.generationReported.connect(reports.append)
    with qtbot.waitSignal(panel.runFinished, timeout=600_000) as finished:
        qtbot.mouseClick(panel.start_button, Qt.MouseButton.LeftButton)
        assert panel.running
    outcome = finished.args[0]
    assert outcome.ok, outcome.error
    result = outcome.result
    assert result.generations_done == 1 and [r.generation for r in reports] == [0, 1]
    assert 0.0 < result.best_fitness < 1.0  # a solved framework's δ̄, not the penalty
    # its variables are the caged strategy's, by name (end and inner sample points)
    before = w.state.document
    assert tuple(result.best_design["variables"]) == workspace.build_problem(before, False).names
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    applied = w.state.document
    assert workspace.strategy_name(applied) == "caged" and applied != before
    np.testing.assert_allclose(workspace.build_problem(applied, False).start, result.best_x,
                               atol=1e-9)
    assert w.undo_stack.undoText() == "Apply best design"


def test_the_numeric_entry_edits_the_selected_caged_handle(make_window, qtbot):
    w = make_window("ellipsoid", solve=False)
    lv = w.layout_view
    assert w.point_editor.rows == {}  # 64 handles: none offered until one is selected
    i = _top_handle(lv, "R3.B1")
    qtbot.mouseClick(lv.viewport(), Qt.MouseButton.LeftButton, pos=lv.handle_view_pos(i))
    assert w.state.selection == i
    name = lv.handles[i].name
    assert list(w.point_editor.rows) == [i]
    before = workspace.sample_points(w.state.document)
    ybox = w.point_editor.findChild(type(w.point_editor.rows[i][1]), f"point.{name}.y")
    typed = round(float(before.points[i][0]) + 0.4, 2)  # mm, as the box holds it
    ybox.setValue(typed)
    after = workspace.sample_points(w.state.document)
    assert after.points[i][0] == pytest.approx(typed, abs=1e-9)
    assert after.points[i][1] == pytest.approx(before.points[i][1], abs=0.006)
    for j in before.partners[i]:  # its mirror images moved with it
        assert math.dist(after.points[j], before.points[j]) > 0.3
    assert w.undo_stack.count() == 1


def test_a_typed_caged_surface_solves_live_and_another_n_restarts_its_layout(make_window):
    w = make_window("hemisphere")
    surface = workspace.typed_surface("implicit", {"F": "x^2/1.5^2 + y^2 + z^2/0.8^2 - 20^2",
                                              "side": "x > 0"})
    w.set_surface(surface, "typed surface")
    assert workspace.strategy_name(w.state.document) == "caged"
    result = w._last_result
    assert result.document is w.state.document and result.solved and not result.solve_error
    assert len(result.ribbons) == 8 and len(w.readout.ribbon_rows()) == 8
    assert w.readout.labels["delta"].text().endswith("%")
    # a moved layout, then 6 ribbons: the 8-ribbon cutting lines cannot carry over
    pts = workspace.sample_points(w.state.document)
    i = pts.names.index("R2.B1")
    w._point_typed(i, pts.points[i][0] + 0.3, pts.points[i][1])
    assert w.state.document.design.cuts is not None
    w.apply_settings(replace(workspace.settings_of(w.state.document), n_ribbons=6))
    assert w.state.document.design.n_ribbons == 6
    assert len(w.layout_view.handles) == 1 + 6 * 8
    assert len(w._last_result.ribbons) == 6 and not w._last_result.solve_error


def test_file_export_of_a_caged_framework_covers_every_ribbon(make_window, qtbot, tmp_path,
                                                              monkeypatch):
    w = make_window("ellipsoid", solve=False)
    out = tmp_path / "fab"
    monkeypatch.setattr(QFileDialog, "getExistingDirectory",
                        staticmethod(lambda *a, **k: str(out)))
    with qtbot.waitSignal(w.exportFinished, timeout=600_000) as done:
        w.export_action.trigger()
    outcome = done.args[0]
    assert outcome.ok, outcome.error
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert any(f.endswith(".dxf") for f in files), files
    # a wedge under each of the 16 bonded ends (8 ribbons, two ends each)
    ends = {m.groups() for f in files if (m := re.match(r"wedges/wedge_r(\d+)_([LR])", f))}
    assert ends == {(str(r), e) for r in range(8) for e in "LR"}, files
    report = json.loads((out / "report.json").read_text())
    assert len(report["wedges"]) == 16
    assert "exported to" in w.statusBar().currentMessage()
