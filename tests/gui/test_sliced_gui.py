"""The studio on a sliced framework (Sec. 3): the gallery offers the arch,
the layout view draws every slice's handles and cutting lines, a drag moves
a handle's mirror partners; with real widgets."""

from __future__ import annotations

import math

from gui_helpers import double_click_preset, drag
from PySide6.QtCore import QPoint

from studio import workspace


def test_the_arch_opens_as_a_sliced_framework_with_every_handle(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    qtbot.waitUntil(lambda: not panel.thumb_timer.isActive(), timeout=60_000)
    assert panel.designable("arch") and "(not yet)" not in panel.preset_item("arch").text()
    # eq. 27 stands on its plane x = 0.5 (docs/surfaces.md, trimmed surfaces)
    assert panel.designable("general-27")
    assert "(not yet)" not in panel.preset_item("general-27").text()
    double_click_preset(qtbot, panel, "arch")
    doc = w.state.document
    assert workspace.surface_key(doc) == "arch" and workspace.strategy_name(doc) == "sliced"
    lv = w.layout_view
    names = [h.name for h in lv.handles]
    assert len(names) == 70  # 7 slices x 2 cutting lines x (A, B, M, C, D)
    assert {n.split(".")[0] for n in names} == {f"S{i}" for i in range(1, 8)}
    assert sum(h.kind == "end" for h in lv.handles) == 28
    # 8 centroid lines (7 slices and the connector), 14 cutting lines
    assert len(lv._line_items) == 8 and len(lv._cut_items) == 14


def test_dragging_an_inner_handle_moves_its_mirror_partners(make_window, qtbot):
    w = make_window("arch", solve=False)
    lv = w.layout_view
    before = w.state.document
    pts = workspace.sample_points(before)
    from studio.gui.layout_view import Handle

    # the handle the mouse takes at B1 of slice 2 (neighbouring handles of a
    # 32 mm wide layout may overlap in the view)
    at = lv.handle_view_pos([h.name for h in lv.handles].index("S2.B1"))
    i = next(item.index for item in lv.items(at) if isinstance(item, Handle))
    assert lv.handles[i].kind == "inner" and len(pts.partners[i]) == 3
    start = lv.handle_view_pos(i)
    drag(lv.viewport(), start, start + QPoint(8, -6), steps=4)
    after = workspace.sample_points(w.state.document)
    assert math.dist(after.points[i], pts.points[i]) > 0.1
    y, z = after.points[i]
    for j in pts.partners[i]:
        py, pz = after.points[j]
        assert math.isclose(abs(py), abs(y), abs_tol=1e-6)
        assert math.isclose(abs(pz), abs(z), abs_tol=1e-6)
    w.undo_action.trigger()
    assert w.state.document == before


def test_the_settings_count_the_connector_as_a_ribbon():
    doc = workspace.preset_document("arch")
    s = workspace.settings_of(doc)
    assert s.n_ribbons == 8  # 7 slices and the connector
    assert workspace.with_settings(doc, s).design == doc.design
    from dataclasses import replace

    fewer = workspace.with_settings(doc, replace(s, n_ribbons=6))
    assert fewer.design.n_slices == 5 and fewer.design.cuts is None


def test_a_typed_open_surface_gets_a_sliced_design_and_a_caged_one_stays_caged():
    saddle = {"kind": "explicit", "f": "0.6*(1 - z^2)*(1 + 0.3*y^2)",
              "y_range": [-0.75, 0.75], "z_range": [-1, 1], "scale": 20.0}
    egg = {"kind": "implicit", "F": "x^2/4 + y^2/9 + (z^2/25)*(1 + 0.3*z/5) - 1",
           "side": "x > 0", "scale": 5.0}
    doc = workspace.new_document(saddle)
    assert workspace.strategy_name(doc) == "sliced" and doc.design.n_slices == 7
    from studio.design.surfaces import resolve_surface

    assert workspace.design_problem(resolve_surface(saddle), 8) is None
    assert workspace.strategy_name(workspace.new_document(egg)) == "caged"
