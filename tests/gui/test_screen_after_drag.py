"""After a drag, the X screen shows the released design at full resolution:
the same pixels as the final shape drawn from scratch.

During a drag the 3D view renders at FAST_SCALE of its pixels and moves the
points of its existing meshes; a frame left over from the drag (a soft,
stretched one, or a mesh whose points were not all moved) would differ from
a fresh full-resolution render of the same shape. Read from the X server,
as in test_screen.py, not from grab().
"""

from __future__ import annotations

from gui_helpers import drag
from PySide6.QtCore import QPoint
from test_screen import changed_share, drawn, save_png, wait_for_screen

from studio.gui.view3d import FAST_SCALE


def test_the_screen_after_a_drag_is_the_final_shape_drawn_afresh(make_window, qtbot):
    w = make_window("hemisphere")
    view = w.view3d
    before = wait_for_screen(qtbot, view, drawn)
    full = tuple(view.plotter.ren_win.GetSize())
    lv = w.layout_view
    i = [h.name for h in lv.handles].index("A")
    start = lv.handle_view_pos(i)
    sizes = []

    def during(_step):
        qtbot.wait(30)  # let the fast frames of the drag reach the screen
        sizes.append(tuple(view.plotter.ren_win.GetSize()))

    drag(lv.viewport(), start, start + QPoint(30, 10), steps=6, on_step=during)
    qtbot.waitUntil(lambda: w._last_result.document is w.state.document, timeout=30_000)
    # the drag rendered fewer pixels, the release renders all of them again
    assert all(s[0] <= round(FAST_SCALE * full[0]) + 1 for s in sizes), (sizes, full)
    assert tuple(view.plotter.ren_win.GetSize()) == full
    assert view.in_place_count > 0  # the drag moved the drawn meshes' points
    after = wait_for_screen(qtbot, view, lambda img: changed_share(before, img) > 0.01)
    save_png(after, "screen_3d_released.png")
    assert drawn(after)

    # the final shape drawn from scratch: new meshes, new actors, one full render
    result = w._last_result
    view.clear_ribbons()
    view.set_ribbons(result.ribbons, result.wedges)
    fresh = wait_for_screen(qtbot, view, lambda img: changed_share(after, img) < 0.002,
                            timeout_s=5.0)
    save_png(fresh, "screen_3d_redrawn.png")
    share = changed_share(after, fresh)
    assert share < 0.002, f"the released view differs from the shape drawn afresh in " \
                          f"{100 * share:.2f} % of the pane"
