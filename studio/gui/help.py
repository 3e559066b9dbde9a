"""Help ▸ Buckle Studio help (F1) and Help ▸ About.

The user guide is ``docs/gui.md``, rendered as Markdown in a QTextBrowser.
It is looked up next to the resources (a bundle that ships ``docs/``), then
in the source tree; when neither has it the window says where it looked
instead of showing nothing.
"""

from __future__ import annotations

import platform
from pathlib import Path

from PySide6.QtCore import Qt, QTimer, qVersion
from PySide6.QtGui import QImageReader, QTextCursor, QTextImageFormat
from PySide6.QtWidgets import QDialog, QDialogButtonBox, QTextBrowser, QVBoxLayout, QWidget

from studio.gui.resources import resource_root

GUIDE = "gui.md"


def guide_candidates() -> list[Path]:
    """Where the user guide may be: next to the resources, then the source tree."""
    root = resource_root()
    return [root / "docs" / GUIDE, root.parent / "docs" / GUIDE,
            Path(__file__).resolve().parents[2] / "docs" / GUIDE]


def guide_path() -> Path | None:
    """The user guide's file, or None when this installation has none."""
    for path in guide_candidates():
        if path.is_file():
            return path
    return None


def guide_markdown() -> str:
    """The guide's Markdown text, or a short note saying where it was looked for."""
    path = guide_path()
    if path is not None:
        try:
            return path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            return f"# Help\n\nThe user guide {path} cannot be read: {exc}"
    looked = "\n".join(f"- `{p}`" for p in dict.fromkeys(guide_candidates()))
    return ("# Help\n\nThe user guide (docs/gui.md) is not installed with this copy of "
            f"Buckle Studio. Looked in:\n\n{looked}\n\nIt is in the project's repository, "
            "docs/gui.md.")


class HelpWindow(QDialog):
    """The user guide in a non-modal window (the design stays editable)."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Buckle Studio help")
        self.setModal(False)
        self.resize(820, 640)
        self.browser = QTextBrowser()
        self.browser.setObjectName("helpBrowser")
        self.browser.setOpenExternalLinks(True)
        path = guide_path()
        if path is not None:
            self.browser.setSearchPaths([str(path.parent)])  # images next to the guide
        self.browser.setMarkdown(guide_markdown())
        self._images = self._image_sizes(path.parent if path is not None else None)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.close)
        layout = QVBoxLayout(self)
        layout.addWidget(self.browser, 1)
        layout.addWidget(buttons)
        self.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)

    def _image_sizes(self, folder: Path | None) -> dict[str, tuple[int, int]]:
        """Natural pixel sizes of the guide's images, by their name in the text."""
        sizes: dict[str, tuple[int, int]] = {}
        if folder is None:
            return sizes
        block = self.browser.document().begin()
        while block.isValid():
            it = block.begin()
            while not it.atEnd():
                fmt = it.fragment().charFormat()
                if fmt.isImageFormat():
                    name = fmt.toImageFormat().name()
                    size = QImageReader(str(folder / name)).size()
                    if size.isValid():
                        sizes[name] = (size.width(), size.height())
                it += 1
            block = block.next()
        return sizes

    def fit_images(self) -> None:
        """Scale the guide's screenshots to the window's width: at their natural
        1920 px they made the guide scroll sideways to be read."""
        room = max(100, self.browser.viewport().width() - 24)
        doc = self.browser.document()
        found = []  # collected first: re-formatting while iterating moves fragments
        block = doc.begin()
        while block.isValid():
            it = block.begin()
            while not it.atEnd():
                frag = it.fragment()
                if frag.charFormat().isImageFormat():
                    found.append((frag.position(), frag.length(),
                                  QTextImageFormat(frag.charFormat().toImageFormat())))
                it += 1
            block = block.next()
        for position, length, image in found:
            natural = self._images.get(image.name())
            if natural is None:
                continue
            w, h = natural
            scale = min(1.0, room / w)
            image.setWidth(w * scale)
            image.setHeight(h * scale)
            cursor = QTextCursor(doc)
            cursor.setPosition(position)
            cursor.setPosition(position + length, QTextCursor.MoveMode.KeepAnchor)
            cursor.setCharFormat(image)

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        # the browser's viewport takes its new width after this event: fit then
        QTimer.singleShot(0, self, self.fit_images)


def show_help(parent: QWidget) -> HelpWindow:
    """Open (or raise) the help window of ``parent``."""
    existing = parent.findChild(HelpWindow)
    if existing is not None and existing.isVisible():
        existing.raise_()
        existing.activateWindow()
        return existing
    window = HelpWindow(parent)
    window.show()
    return window


def about_text() -> str:
    """Rich text of Help ▸ About: what the studio is, versions of its parts."""
    import studio

    try:
        # the one module that holds the version: `import vtk` loads all of VTK
        # (seconds), and the desktop bundle ships only the modules the studio uses
        from vtkmodules.vtkCommonCore import vtkVersion

        vtk_version = vtkVersion.GetVTKVersion()
    except Exception:  # noqa: BLE001 - VTK missing or broken: About still opens
        vtk_version = "not available"
    return (
        f"<h3>Buckle Studio {studio.__version__}</h3>"
        "<p>Inverse design of 3D surfaces made by buckling-guided assembly: choose a target "
        "surface, move the sample points, and the studio designs the flat ribbons, solves "
        "their assembly and shows how close it comes (δ̄).</p>"
        "<p>Strategies: central (surfaces of revolution, Sec. 2.1) and caged frameworks "
        "(any closed caged surface, Sec. 2.5.2). The sliced strategy for open surfaces "
        "(Sec. 3) is not built yet.</p>"
        f"<p>Python {platform.python_version()}, Qt {qVersion()}, VTK {vtk_version}</p>"
        "<p>Press F1 for the user guide.</p>"
    )
