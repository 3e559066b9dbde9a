"""The resource helper finds the data in a source tree and in a frozen bundle."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from studio.gui import resources

ROOT = Path(__file__).resolve().parents[2]


def test_source_tree_resources_are_the_repository_s():
    assert resources.resource_root() == ROOT / "resources"
    assert resources.resource_path("icons", "studio.svg").is_file()
    assert (resources.resource_root() / "presets" / "hemisphere.json").is_file()


def test_a_frozen_app_looks_in_its_unpacked_folder(tmp_path, monkeypatch):
    """What PyInstaller sets: sys.frozen, and sys._MEIPASS (the _internal folder)."""
    monkeypatch.setattr(sys, "frozen", True, raising=False)
    monkeypatch.setattr(sys, "_MEIPASS", str(tmp_path), raising=False)
    assert resources.resource_root() == tmp_path / "resources"
    assert resources.resource_path("icons", "studio.svg") == \
        tmp_path / "resources" / "icons" / "studio.svg"
    # the user guide of Help comes from the bundle's resources/docs first
    pytest.importorskip("PySide6")
    from studio.gui import help as help_mod

    guide = tmp_path / "resources" / "docs" / "gui.md"
    guide.parent.mkdir(parents=True)
    guide.write_text("# the bundle's guide\n", encoding="utf-8")
    assert help_mod.guide_candidates()[0] == guide
    assert help_mod.guide_path() == guide


def test_a_frozen_app_without_meipass_uses_the_executable_s_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "frozen", True, raising=False)
    monkeypatch.delattr(sys, "_MEIPASS", raising=False)
    exe = tmp_path / "buckle-studio"
    exe.write_bytes(b"")
    monkeypatch.setattr(sys, "executable", str(exe))
    assert resources.resource_root() == tmp_path / "resources"


@pytest.mark.gui
def test_the_application_has_the_studio_icon(qapp):
    from PySide6.QtGui import QIcon

    from studio.gui.app import application

    qapp.setWindowIcon(QIcon())
    app = application()
    icon = app.windowIcon()
    assert not icon.isNull()
    pixmap = icon.pixmap(48, 48)
    assert not pixmap.isNull(), "the SVG icon does not render (QtSvg's icon engine missing?)"
    image = pixmap.toImage()
    # the icon's red dome line is drawn, not an empty square
    colours = {image.pixelColor(x, y).name() for x in range(0, 48, 2) for y in range(0, 48, 2)}
    assert len(colours) > 3, colours
    assert app.desktopFileName() == "buckle-studio"
