"""The Surface panel: typed expressions validated as you type, presets, draw mode."""

from __future__ import annotations

from gui_helpers import drag, save_shot
from PySide6.QtCore import QPoint, Qt

from studio import workspace


def _type(qtbot, edit, text):
    """Replace the field's text by typing, as a user does."""
    edit.setFocus()
    qtbot.keyClick(edit, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(edit, Qt.Key.Key_Delete)
    qtbot.keyClicks(edit, text)



def test_malformed_expression_shows_column_and_keeps_surface(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(1)  # Expression (the editor sits in a scroll area)
    editor = panel.expression
    assert editor.kind == "implicit"
    key_before, doc_before = workspace.surface_key(w.state.document), w.state.document
    with qtbot.waitSignal(editor.validationChanged, timeout=5000) as blocker:
        _type(qtbot, editor.fields["implicit"]["F"], "x^2 + y^2 + open(z)")
    assert blocker.args[0] is False
    message = editor.message.text()
    assert "unknown name 'open'" in message and "(column 13)" in message
    assert editor.fields["implicit"]["F"].cursorPosition() == 12  # at the bad token
    assert workspace.surface_key(w.state.document) == key_before
    assert w.state.document is doc_before
    save_shot(panel, "05_expression_error")

    # a valid surface (a smaller sphere) replaces the target
    with qtbot.waitSignal(w.state.surfaceChanged, timeout=10_000):
        _type(qtbot, editor.fields["implicit"]["F"], "x^2 + y^2 + z^2 - 20^2")
    assert "valid" in editor.message.text()
    spec = workspace.design_of(w.state.document).surface
    assert isinstance(spec, dict) and spec["F"] == "x^2 + y^2 + z^2 - 20^2"
    boundary, _ = workspace.domain_drawing(spec)
    assert abs(abs(boundary).max() - 20.0) < 0.1
    # one undo step brings the hemisphere back
    w.undo_action.trigger()
    assert workspace.surface_key(w.state.document) == key_before


def test_bad_side_condition_names_its_field(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    editor = w.surface_panel.expression
    with qtbot.waitSignal(editor.validationChanged, timeout=5000) as blocker:
        _type(qtbot, editor.fields["implicit"]["side"], "x >")
    assert blocker.args[0] is False
    assert editor.message.text().startswith("<span") and "side" in editor.message.text()
    assert workspace.surface_key(w.state.document) == "hemisphere"


def test_explicit_form_and_range_message(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    editor = w.surface_panel.expression
    editor.form.setCurrentIndex(list(editor.FORMS).index("explicit"))
    with qtbot.waitSignal(editor.validationChanged, timeout=5000) as blocker:
        _type(qtbot, editor.fields["explicit"]["y_range"], "-24")
    assert blocker.args[0] is False and "two values" in editor.message.text()
    with qtbot.waitSignal(w.state.surfaceChanged, timeout=10_000):
        _type(qtbot, editor.fields["explicit"]["y_range"], "-24, 24")
    assert workspace.design_of(w.state.document).surface["kind"] == "explicit"


def test_preset_gallery_loads_preset_with_thumbnails(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    gallery = w.surface_panel.gallery
    qtbot.waitUntil(lambda: not w.surface_panel.thumb_timer.isActive(), timeout=60_000)
    item = w.surface_panel.preset_item("paraboloid")
    assert item is not None and not item.icon().isNull()
    gallery.doItemsLayout()  # icon mode lays out lazily; place items before aiming
    rect = gallery.visualItemRect(item)
    assert gallery.itemAt(rect.center()) is item
    with qtbot.waitSignal(w.state.surfaceChanged, timeout=30_000):
        # a real double-click: press/release, then the double-click event
        qtbot.mouseClick(gallery.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
        qtbot.mouseDClick(gallery.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert workspace.surface_key(w.state.document) == "paraboloid"
    save_shot(w, "06_paraboloid")


def test_draw_mode_generatrix_edit_and_use(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(2)
    editor = panel.profile
    qtbot.waitExposed(editor)
    n0 = len(editor.profile())
    # double-click in empty space adds a point
    target = editor.mapFromScene(18.0, -20.0)
    with qtbot.waitSignal(editor.profileChanged, timeout=2000):
        qtbot.mouseDClick(editor.viewport(), Qt.MouseButton.LeftButton, pos=target)
    assert len(editor.profile()) == n0 + 1
    # right-click on it removes it again
    with qtbot.waitSignal(editor.profileChanged, timeout=2000):
        qtbot.mouseClick(editor.viewport(), Qt.MouseButton.RightButton, pos=target)
    assert len(editor.profile()) == n0
    # or select it and press Delete
    with qtbot.waitSignal(editor.profileChanged, timeout=2000):
        qtbot.mouseDClick(editor.viewport(), Qt.MouseButton.LeftButton, pos=target)
    qtbot.mouseClick(editor.viewport(), Qt.MouseButton.LeftButton, pos=target)
    editor.setFocus()
    with qtbot.waitSignal(editor.profileChanged, timeout=2000):
        qtbot.keyClick(editor, Qt.Key.Key_Delete)
    assert len(editor.profile()) == n0
    # drag the second point up by some pixels: its x grows
    before = editor.profile()[1].copy()
    p = editor.point_view_pos(1)
    with qtbot.waitSignal(editor.profileChanged, timeout=2000):
        drag(editor.viewport(), p, p + QPoint(0, -8), steps=4)
    assert editor.profile()[1][1] > before[1]
    save_shot(panel, "07_draw_mode")
    with qtbot.waitSignal(w.state.surfaceChanged, timeout=30_000):
        qtbot.mouseClick(panel.apply_profile, Qt.MouseButton.LeftButton)
    spec = workspace.design_of(w.state.document).surface
    assert spec["kind"] == "revolution" and len(spec["control_points"]) == n0


def test_gallery_says_which_presets_can_be_designed_and_explains_the_others(
        make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    qtbot.waitUntil(lambda: not panel.thumb_timer.isActive(), timeout=60_000)
    designable = {"hemisphere", "paraboloid", "sinusoid", "drum",  # central
                  "ellipsoid", "ellipsoid-printed", "caged-23", "caged-24",  # caged
                  "arch", "general-26", "general-27", "general-28", "general-29"}  # sliced
    for name in workspace.preset_names():
        item = panel.preset_item(name)
        if name in designable:
            assert panel.designable(name) and item.text() == name
        else:  # greyed, marked, and the tooltip says why
            assert not panel.designable(name)
            assert "(not yet)" in item.text()
            assert item.foreground().color().name() == "#808080"
            assert item.toolTip().startswith("not designable: ")
    # eq. 29, the last preset refused (it touches the platform only along its
    # seam), is designed along its rings now: tests/gui/test_sliced_rings_gui.py;
    # no preset is refused any more, so the refusal's display has no preset to
    # show it on


def test_expression_message_wraps_and_keeps_its_full_text(make_window, qtbot):
    w = make_window("hemisphere", solve=False)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(1)
    editor = panel.expression
    w.resize(1280, 720)
    w.resizeDocks([w.docks["Surface"]], [250], Qt.Orientation.Horizontal)  # a narrow dock
    long_text = "x^2 + y^2 + z^2 - 25^2 + " + " + ".join(f"unknownname{i}" for i in range(8))
    with qtbot.waitSignal(editor.validationChanged, timeout=5000):
        _type(qtbot, editor.fields["implicit"]["F"], long_text)
    qtbot.wait(50)
    label = editor.message
    assert label.wordWrap()
    assert "unknown name" in label.toolTip() and "column" in label.toolTip()
    # wrapped inside the dock, not wider than it: nothing cut off at the right
    assert label.width() <= editor.width()
    fm = label.fontMetrics()
    assert fm.horizontalAdvance(label.toolTip()) > label.width()  # long enough to need a wrap
    assert label.height() >= 2 * fm.height()  # and it did wrap onto more lines


def test_expression_message_sits_under_the_fields_of_the_form_shown(make_window, qtbot):
    """The stack kept the height of its five-row parametric page: under the two
    implicit fields the message sat at the dock's bottom edge, half hidden."""
    w = make_window("hemisphere", solve=False)
    w.resize(1280, 720)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(1)
    editor = panel.expression
    qtbot.waitUntil(editor.isVisible, timeout=5000)
    for form in ("implicit", "explicit", "parametric", "implicit"):
        editor.form.setCurrentIndex(list(editor.FORMS).index(form))
        qtbot.wait(50)
        fields = list(editor.fields[form].values())
        last = fields[-1]
        bottom = last.mapTo(editor, last.rect().bottomLeft()).y()
        gap = editor.message.y() - bottom
        assert 0 <= gap <= 3 * editor.layout().spacing() + 12, (form, gap)
        # the message is inside the dock, or the tab scrolls to it (five parametric rows)
        area = panel.tabs.currentWidget()
        top = editor.message.mapTo(area, editor.message.rect().topLeft()).y()
        fits = top + editor.message.fontMetrics().height() <= area.height()
        assert fits or area.verticalScrollBar().maximum() > 0, (form, top)
        if form != "parametric":
            assert fits, (form, top, area.height())


def test_draw_tab_hint_is_not_cut_at_1280_x_720(make_window, qtbot):
    """The Draw tab's two-line hint was squeezed into one line's height: its
    first line was cut off at the top of the tab."""
    from PySide6.QtWidgets import QLabel

    w = make_window("hemisphere", solve=False)
    w.resize(1280, 720)
    qtbot.waitUntil(lambda: (w.width(), w.height()) == (1280, 720), timeout=5000)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(2)
    hint = panel.findChild(QLabel, "drawHint")
    qtbot.waitUntil(hint.isVisible, timeout=5000)
    qtbot.wait(100)
    need = hint.heightForWidth(hint.width())
    assert need > hint.fontMetrics().height()  # two lines in this dock
    assert hint.height() >= need, (hint.height(), need)
    assert hint.y() >= 0
    # and the generatrix editor still has room under it
    assert panel.profile.isVisible() and panel.profile.height() >= 100


def test_a_trimmed_parametric_surface_keeps_its_plane_in_the_editor(make_window, qtbot):
    """The Expression tab had no field for a parametric surface's assembly plane:
    eq. 27's fields typed back floated the surface off the platform again."""
    w = make_window("general-27", solve=False)
    panel = w.surface_panel
    panel.tabs.setCurrentIndex(1)
    editor = panel.expression
    assert editor.kind == "parametric"
    plane = editor.fields["parametric"]["plane"]
    assert plane.text() == "0.5"
    assert "plane" not in editor.message.text()  # in its field, not listed as missing from them
    # a plane above the whole surface is refused on the plane field, the target kept
    key_before = workspace.surface_key(w.state.document)
    with qtbot.waitSignal(editor.validationChanged, timeout=20_000) as blocker:
        _type(qtbot, plane, "2")
    assert blocker.args[0] is False
    assert editor.last_error is not None and editor.last_error.field == "plane"
    assert "nothing stands above it" in editor.message.text()
    assert workspace.surface_key(w.state.document) == key_before
