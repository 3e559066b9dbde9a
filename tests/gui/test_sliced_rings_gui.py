"""The studio on eq. 29's cone band, sliced along its rings (issue 13): the
gallery offers it, the layout view draws the four rings' handles (their A
and D astride the seam) and cutting lines; with real widgets."""

from __future__ import annotations

from gui_helpers import double_click_preset

from studio import workspace


def test_the_cone_band_opens_as_four_rings_with_their_handles(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    qtbot.waitUntil(lambda: not panel.thumb_timer.isActive(), timeout=60_000)
    assert panel.designable("general-29")
    assert "(not yet)" not in panel.preset_item("general-29").text()
    double_click_preset(qtbot, panel, "general-29")
    doc = w.state.document
    assert workspace.surface_key(doc) == "general-29" and workspace.strategy_name(doc) == "sliced"
    assert doc.design.family == "lines" and doc.design.n_slices == 4
    assert "not designable" not in panel.gallery_message.text()
    lv = w.layout_view
    names = [h.name for h in lv.handles]
    assert len(names) == 40  # 4 rings x 2 cutting lines x (A, B, M, C, D)
    assert {n.split(".")[0] for n in names} == {f"S{i}" for i in range(1, 5)}
    pts = workspace.sample_points(doc)
    ends = [i for i, h in enumerate(lv.handles) if h.kind == "end"]
    assert len(ends) == 16
    for i in ends:  # every ring's ends astride the seam z = 0, y in [-24, -8] mm
        y, z = pts.points[i]
        assert -24.0 < y < -8.0 and 0.9 < abs(z) < 1.1, (lv.handles[i].name, y, z)
    # 5 centroid lines (4 rings and the connector), 8 cutting lines
    assert len(lv._line_items) == 5 and len(lv._cut_items) == 8
