"""The Surface panel: pick a preset, type a surface, or draw a generatrix.

Three tabs, each ending in one signal, ``surfaceChosen(surface, label)``:

- Gallery: the presets as thumbnails (a height map of the lift over D drawn
  into a QImage; no VTK needed), activate one to load it.
- Expression: implicit F(x,y,z) = 0 with its side condition, explicit
  x = f(y, z), or parametric (x, y, z)(u, v) with ranges. Typing is debounced
  (single-shot QTimer); the compiler's message and column are shown inline and
  the last valid surface stays on screen until the text is valid again.
- Draw: a generatrix x(ρ) for a surface of revolution (profile_editor).

Surfaces are built from a spec dict through the core (``core.surface_from_spec``);
the panel adds no geometry of its own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from PySide6.QtCore import QSize, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QLabel,
    QLineEdit,
    QListView,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QSizePolicy,
    QStackedWidget,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from studio.gui import core
from studio.gui.profile_editor import ProfileEditor

DEBOUNCE_MS = 300
THUMB = 64
_THUMBNAILS: dict[str, QImage] = {}  # preset name -> height map, for the session


def height_map(surface: Any, size: int = THUMB) -> QImage:
    """A small image of the lift over D (bright = high, transparent outside D)."""
    b = np.asarray(surface.domain.boundary, dtype=float)
    (y0, z0), (y1, z1) = b.min(axis=0), b.max(axis=0)
    half = 0.5 * max(y1 - y0, z1 - z0) * 1.05
    cy, cz = 0.5 * (y0 + y1), 0.5 * (z0 + z1)
    ys = np.linspace(cy - half, cy + half, size)
    zs = np.linspace(cz + half, cz - half, size)  # image rows go down: z up
    Y, Z = np.meshgrid(ys, zs)
    with np.errstate(all="ignore"):
        try:
            X = np.asarray(surface.lift(Y.ravel(), Z.ravel()), dtype=float).reshape(Y.shape)
        except Exception:  # a surface that cannot lift everywhere: no thumbnail
            X = np.full(Y.shape, np.nan)
    ok = np.isfinite(X)
    image = QImage(size, size, QImage.Format.Format_ARGB32)
    image.fill(QColor(0, 0, 0, 0))
    if not ok.any():
        return image
    lo, hi = float(np.nanmin(X)), float(np.nanmax(X))
    t = np.where(ok, (X - lo) / (hi - lo if hi > lo else 1.0), 0.0)
    # a two-colour ramp (dark blue -> yellow), cheap and readable at 72 px
    r = (30 + 225 * t).astype(np.uint32)
    g = (40 + 180 * t).astype(np.uint32)
    bl = (120 - 80 * t).astype(np.uint32)
    argb = np.where(ok, (255 << 24) | (r << 16) | (g << 8) | bl, 0).astype(np.uint32)
    buf = np.ascontiguousarray(argb)
    image = QImage(buf.data, size, size, 4 * size, QImage.Format.Format_ARGB32).copy()
    return image


class _Gallery(QListWidget):
    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setViewMode(QListView.ViewMode.IconMode)
        self.setIconSize(QSize(THUMB, THUMB))
        self.setResizeMode(QListView.ResizeMode.Adjust)
        self.setMovement(QListView.Movement.Static)
        self.setSpacing(4)
        self.setWordWrap(True)
        # a fixed grid: thumbnails arrive after the items and must not re-flow them
        self.setGridSize(QSize(THUMB + 30, THUMB + 38))


class ExpressionEditor(QWidget):
    """Typed surfaces, validated as you type."""

    surfaceValid = Signal(object, str)  # surface, label
    validationChanged = Signal(bool, str)  # ok, message

    FORMS = {
        "implicit": "Implicit F(x, y, z) = 0",
        "explicit": "Explicit x = f(y, z)",
        "parametric": "Parametric (x, y, z)(u, v)",
    }

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.form = QComboBox()
        for key, label in self.FORMS.items():
            self.form.addItem(label, key)
        self.stack = QStackedWidget()
        self.fields: dict[str, dict[str, QLineEdit]] = {}
        defaults = core.EXPRESSION_DEFAULTS
        for key in self.FORMS:
            page = QWidget()
            f = QFormLayout(page)
            self.fields[key] = {}
            for name, label, text in defaults[key]:
                edit = QLineEdit(text)
                edit.setObjectName(f"{key}.{name}")
                edit.textEdited.connect(self._schedule)
                f.addRow(label, edit)
                self.fields[key][name] = edit
            self.stack.addWidget(page)
        self.stack.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)
        self.form.currentIndexChanged.connect(self._form_changed)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        self.message.setObjectName("expressionMessage")
        self.message.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.timer = QTimer(self, objectName="expression-debounce")
        self.timer.setSingleShot(True)
        self.timer.setInterval(DEBOUNCE_MS)
        self.timer.timeout.connect(self.validate)
        layout = QVBoxLayout(self)
        layout.addWidget(self.form)
        layout.addWidget(self.stack)
        layout.addWidget(self.message)
        layout.addStretch(1)
        self.last_error: core.SurfaceProblem | None = None

    @property
    def kind(self) -> str:
        return str(self.form.currentData())

    def _form_changed(self) -> None:
        self.stack.setCurrentIndex(self.form.currentIndex())
        self._schedule()

    def _schedule(self, *_: Any) -> None:
        self.timer.start()  # restarts: validation waits for a pause in typing

    def spec(self) -> dict[str, str]:
        return {name: edit.text() for name, edit in self.fields[self.kind].items()}

    def validate(self) -> bool:
        """Build the surface from the fields; show the message inline if it fails."""
        self.timer.stop()
        for edit in self.fields[self.kind].values():
            edit.setStyleSheet("")
        try:
            surface = core.typed_surface(self.kind, self.spec())
        except core.SurfaceProblem as problem:
            self.last_error = problem
            where = f" (column {problem.column})" if problem.column is not None else ""
            self.message.setText(f"<span style='color:#b00000'>{problem.field}: "
                                 f"{problem.message}{where}</span>")
            edit = self.fields[self.kind].get(problem.field)
            if edit is not None:
                edit.setStyleSheet("background: #ffe0e0")
                if problem.column is not None:
                    edit.setCursorPosition(max(0, problem.column - 1))
            self.validationChanged.emit(False, self.message.text())
            return False
        self.last_error = None
        self.message.setText("<span style='color:#006000'>valid</span>")
        self.validationChanged.emit(True, "")
        self.surfaceValid.emit(surface, self.FORMS[self.kind])
        return True


class SurfacePanel(QWidget):
    """Preset gallery, expression editor and draw mode."""

    surfaceChosen = Signal(object, str)  # surface (or a preset's name), label

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.tabs = QTabWidget()
        self.gallery = _Gallery()
        self.gallery.itemActivated.connect(self._preset_activated)
        self.expression = ExpressionEditor()
        self.expression.surfaceValid.connect(self.surfaceChosen)
        self.profile = ProfileEditor()
        self.profile.profileChanged.connect(self._profile_preview)
        self.apply_profile = QPushButton("Use this generatrix")
        self.apply_profile.clicked.connect(self._profile_apply)
        self.profile_message = QLabel("")
        self.profile_message.setWordWrap(True)
        draw = QWidget()
        dl = QVBoxLayout(draw)
        dl.addWidget(QLabel("ρ → (mm), x ↑ (mm). Double-click adds, drag moves, "
                            "right-click or Delete removes a point."))
        dl.addWidget(self.profile, 1)
        dl.addWidget(self.apply_profile)
        dl.addWidget(self.profile_message)
        self.tabs.addTab(self.gallery, "Presets")
        self.tabs.addTab(self.expression, "Expression")
        self.tabs.addTab(draw, "Draw")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.tabs)
        self._fill_gallery()
        self._profile_preview(self.profile.profile())

    def _fill_gallery(self) -> None:
        """List the presets now; draw their thumbnails one per event-loop turn.

        Lifting a parametric preset over a grid takes a while, so the window
        opens first and the thumbnails appear one after the other (cached for
        the session).
        """
        self._pending_thumbs: list[QListWidgetItem] = []
        blank = QPixmap(THUMB, THUMB)  # full-size placeholder: items keep their size
        blank.fill(QColor(0, 0, 0, 0))
        for name in core.preset_names():
            item = QListWidgetItem(QIcon(blank), name)
            item.setData(Qt.ItemDataRole.UserRole, name)
            self.gallery.addItem(item)
            self._pending_thumbs.append(item)
        self.thumb_timer = QTimer(self, objectName="thumbnails", interval=0)
        self.thumb_timer.timeout.connect(self._next_thumbnail)
        self.thumb_timer.start()

    def _next_thumbnail(self) -> None:
        if not self._pending_thumbs:
            self.thumb_timer.stop()
            return
        item = self._pending_thumbs.pop(0)
        name = item.data(Qt.ItemDataRole.UserRole)
        try:
            image = _THUMBNAILS.get(name)
            if image is None:
                image = _THUMBNAILS[name] = height_map(core.preset_surface(name))
            item.setIcon(QIcon(QPixmap.fromImage(image)))
            item.setToolTip(core.preset_description(name))
        except Exception as exc:  # a broken preset must not break the panel
            item.setToolTip(f"cannot load: {exc}")

    def stop(self) -> None:
        """Stop background work (window closing)."""
        self.thumb_timer.stop()
        self.expression.timer.stop()

    def select_preset(self, name: str) -> None:
        """Mark ``name`` in the gallery (without loading it)."""
        for i in range(self.gallery.count()):
            if self.gallery.item(i).data(Qt.ItemDataRole.UserRole) == name:
                self.gallery.setCurrentRow(i)

    def preset_item(self, name: str) -> QListWidgetItem | None:
        for i in range(self.gallery.count()):
            item = self.gallery.item(i)
            if item.data(Qt.ItemDataRole.UserRole) == name:
                return item
        return None

    def _preset_activated(self, item: QListWidgetItem) -> None:
        # a preset goes into the document by name (the project file says "hemisphere")
        name = item.data(Qt.ItemDataRole.UserRole)
        self.surfaceChosen.emit(name, f"preset {name}")

    def _profile_preview(self, profile: np.ndarray) -> None:
        """Check the generatrix as it is edited and draw the core's curve."""
        try:
            curve = core.generatrix_curve(core.revolution_surface(profile))
        except core.SurfaceProblem as problem:
            self.profile.set_preview(None)
            self.profile_message.setText(f"<span style='color:#b00000'>{problem.message}</span>")
            self.apply_profile.setEnabled(False)
            return
        self.profile.set_preview(curve)
        self.profile_message.setText("")
        self.apply_profile.setEnabled(True)

    def _profile_apply(self) -> None:
        try:
            surface = core.revolution_surface(self.profile.profile())
        except core.SurfaceProblem as problem:
            self.profile_message.setText(f"<span style='color:#b00000'>{problem.message}</span>")
            return
        self.profile_message.setText("")
        self.surfaceChosen.emit(surface, "drawn generatrix")
