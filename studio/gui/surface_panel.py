"""The Surface panel: pick a preset, type a surface, or draw a generatrix.

Three tabs, each ending in one signal, ``surfaceChosen(surface, label)``:

- Gallery: the presets as thumbnails (a height map of the lift over D drawn
  into a QImage; no VTK needed), activate one to load it.
- Expression: implicit F(x,y,z) = 0 with its side condition, explicit
  x = f(y, z), or parametric (x, y, z)(u, v) with ranges. Typing is debounced
  (single-shot QTimer); the compiler's message and column are shown inline and
  the last valid surface stays on screen until the text is valid again.
- Draw: a generatrix x(ρ) for a surface of revolution (profile_editor).

Surfaces are built from a spec dict through the workspace (``workspace.typed_surface``);
the panel adds no geometry of its own.
"""

from __future__ import annotations

import html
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
    QScrollArea,
    QSizePolicy,
    QStackedWidget,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from studio import workspace
from studio.gui.profile_editor import ProfileEditor
from studio.gui.thumbnails import THUMB, child_init, height_map_argb, preset_thumbnail

DEBOUNCE_MS = 300
THUMB_POLL_MS = 50  # how often finished thumbnails are collected
_THUMBNAILS: dict[str, tuple[QImage, str]] = {}  # preset -> (height map, tooltip)
NOT_DESIGNABLE = "(not yet)"  # under the name of a preset the studio cannot design
GALLERY_HINT = ("Double-click a preset to load it. Greyed ones " + NOT_DESIGNABLE
                + " need a strategy not built yet.")

#: what each expression field means, with units (its tooltip)
FIELD_TIPS = {
    "F": "F(x, y, z) = 0 defines the surface; x is the height above the platform, y and z "
         "lie in it (mm). Operators + - * / ^, functions sin cos sqrt exp log …, pi",
    "side": "which side of F = 0 is the surface's outside, e.g. x > 0 (keeps the dome above "
            "the platform)",
    "f": "the height x = f(y, z) above the platform, mm",
    "y_range": "low, high of y over which f is defined, mm",
    "z_range": "low, high of z over which f is defined, mm",
    "x": "x(α, β): the height above the platform, mm",
    "y": "y(α, β) in the platform plane, mm",
    "z": "z(α, β) in the platform plane, mm",
    "alpha_range": "low, high of the parameter α (radians; pi allowed)",
    "beta_range": "low, high of the parameter β (radians; pi allowed)",
    "plane": "optional: the surface stands on the platform where it crosses x = this value "
             "(equation units): the part below is cut away and the rest lowered onto x = 0; "
             "empty: as written",
}


def _esc(text: str) -> str:
    """Text for a rich-text label (quotes kept as typed)."""
    return html.escape(text, quote=False)


def height_map(surface: Any, size: int = THUMB) -> QImage:
    """A small image of the lift over D (bright = high, transparent outside D)."""
    return _argb_image(height_map_argb(surface, size))


def _argb_image(argb: np.ndarray) -> QImage:
    argb = np.ascontiguousarray(argb, dtype=np.uint32)
    h, w = argb.shape
    return QImage(argb.data, w, h, 4 * w, QImage.Format.Format_ARGB32).copy()


class _WrappedLabel(QLabel):
    """A word-wrapped label that keeps the height of all its lines: in a tight
    dock a plain one was squeezed to fewer lines and its first line cut."""

    def __init__(self, text: str = "", parent: QWidget | None = None) -> None:
        super().__init__(text, parent)
        self.setWordWrap(True)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Minimum)

    def _fit(self) -> None:
        need = self.heightForWidth(max(1, self.width())) if self.text() else 0
        if need != self.minimumHeight():
            self.setMinimumHeight(max(0, need))

    def setText(self, text: str) -> None:
        super().setText(text)
        self._fit()

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._fit()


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
        self.form.setToolTip("how the surface is written: an implicit equation F = 0, a "
                             "height x = f(y, z), or a parametric patch; lengths in mm")
        self.stack = QStackedWidget()
        self.fields: dict[str, dict[str, QLineEdit]] = {}
        defaults = workspace.EXPRESSION_DEFAULTS
        for key in self.FORMS:
            page = QWidget()
            f = QFormLayout(page)
            self.fields[key] = {}
            for name, label, text in defaults[key]:
                edit = QLineEdit(text)
                edit.setObjectName(f"{key}.{name}")
                edit.setToolTip(FIELD_TIPS.get(name, label))
                edit.textEdited.connect(self._schedule)
                f.addRow(label, edit)
                self.fields[key][name] = edit
            self.stack.addWidget(page)
        self.stack.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)
        self.stack.currentChanged.connect(self._fit_page)
        self.form.currentIndexChanged.connect(self._form_changed)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        # a long message wraps inside the dock's width instead of widening it
        self.message.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.message.setMinimumWidth(60)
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
        self._fit_page(self.stack.currentIndex())
        self.last_error: workspace.SurfaceProblem | None = None

    def _fit_page(self, index: int) -> None:
        """The stack as tall as the page shown: sized for the five-row parametric
        page, it pushed the implicit form's message to the dock's bottom edge."""
        for i in range(self.stack.count()):
            policy = (QSizePolicy.Policy.Preferred if i == index
                      else QSizePolicy.Policy.Ignored)
            self.stack.widget(i).setSizePolicy(policy, policy)
        self.stack.updateGeometry()

    @property
    def kind(self) -> str:
        return str(self.form.currentData())

    def show_surface(self, spec: dict, label: str) -> None:
        """Put the loaded surface's own expression in the fields (not a default).

        Spec keys this editor has no field for (scale, region, parameters) are
        named in the message: the fields alone would type another surface.
        """
        kind = spec.get("kind")
        if kind not in self.fields:
            self._note(f"the loaded surface ({label}) is a {kind} surface; this tab types "
                       "implicit, explicit and parametric ones")
            return
        self.timer.stop()
        if self.kind != kind:
            self.form.blockSignals(True)
            self.form.setCurrentIndex(list(self.FORMS).index(kind))
            self.stack.setCurrentIndex(self.form.currentIndex())
            self.form.blockSignals(False)
        changed = False
        for name, edit in self.fields[kind].items():
            value = spec.get(name)
            if value is None:
                text = ""
            elif isinstance(value, list | tuple):
                text = ", ".join(str(v) for v in value)
            else:
                text = str(value)
            if edit.text().strip() != text:
                changed = True
                edit.setText(text)
                edit.setCursorPosition(0)
            edit.setStyleSheet("")
        extras = {k: v for k, v in spec.items() if k != "kind" and k not in self.fields[kind]}
        scale = extras.pop("scale", None)
        notes = []
        if scale not in (None, 1, 1.0):
            notes.append(f"coordinates scaled by {scale} mm")
        notes += [f"{k} {v}" for k, v in extras.items()]
        self.last_error = None
        if not changed and not notes:  # what was typed is what got loaded
            self.message.setText("<span style='color:#006000'>valid: this surface is "
                                 "loaded</span>")
            self.message.setToolTip("")
            return
        self._note(f"showing the loaded surface: {label}"
                   + (f" ({'; '.join(notes)}: not in these fields, so an edit here types a "
                      "new surface without them)" if notes else ""))

    def _note(self, text: str) -> None:
        self.message.setText(f"<span style='color:#404040'>{_esc(text)}</span>")
        self.message.setToolTip(text)

    def show_refusal(self, text: str) -> None:
        """A valid surface the studio cannot design: say so where it was typed."""
        self.message.setText(f"<span style='color:#b00000'>{_esc(text)}</span>")
        self.message.setToolTip(text)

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
            surface = workspace.typed_surface(self.kind, self.spec())
        except workspace.SurfaceProblem as problem:
            self.last_error = problem
            where = f" (column {problem.column})" if problem.column is not None else ""
            plain = f"{problem.field}: {problem.message}{where}"
            self.message.setText(f"<span style='color:#b00000'>{_esc(plain)}</span>")
            self.message.setToolTip(plain)
            edit = self.fields[self.kind].get(problem.field)
            if edit is not None:
                edit.setStyleSheet("background: #ffe0e0")
                if problem.column is not None:
                    edit.setCursorPosition(max(0, problem.column - 1))
            self.validationChanged.emit(False, self.message.text())
            return False
        self.last_error = None
        self.message.setText("<span style='color:#006000'>valid</span>")
        self.message.setToolTip("")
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
        self.profile_message = _WrappedLabel("")
        draw = QWidget()
        dl = QVBoxLayout(draw)
        hint = _WrappedLabel("ρ → (mm), x ↑ (mm). Double-click adds, drag moves, "
                             "right-click or Delete removes a point.")
        hint.setObjectName("drawHint")
        dl.addWidget(hint)
        dl.addWidget(self.profile, 1)
        dl.addWidget(self.apply_profile)
        dl.addWidget(self.profile_message)
        self.gallery_message = _WrappedLabel(GALLERY_HINT)
        self.gallery_message.setObjectName("galleryMessage")
        presets = QWidget()
        pl = QVBoxLayout(presets)
        pl.setContentsMargins(0, 0, 0, 0)
        pl.addWidget(self.gallery, 1)
        pl.addWidget(self.gallery_message)
        expression = QScrollArea()
        expression.setWidget(self.expression)
        expression.setWidgetResizable(True)
        expression.setFrameShape(QScrollArea.Shape.NoFrame)
        self.tabs.addTab(presets, "Presets")
        self.tabs.addTab(expression, "Expression")
        self.tabs.addTab(draw, "Draw")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.tabs)
        self._fill_gallery()
        self._profile_preview(self.profile.profile())

    def _fill_gallery(self) -> None:
        """List the presets now; their thumbnails come from a child process.

        Lifting a parametric preset over a grid takes about half a second in
        Python, so the height maps are computed by one spawned, low-priority
        process (``studio.gui.thumbnails``) and a timer on the GUI thread only
        turns finished arrays into icons (cached for the session). The window,
        and a drag in it, never waits for a thumbnail.
        """
        self._pending_thumbs: list[tuple[QListWidgetItem, Any]] = []
        self._thumb_pool = None
        blank = QPixmap(THUMB, THUMB)  # full-size placeholder: items keep their size
        blank.fill(QColor(0, 0, 0, 0))
        missing = []
        for name in workspace.preset_names():
            problem = workspace.preset_problem(name)
            item = QListWidgetItem(QIcon(blank), name if problem is None
                                   else f"{name}\n{NOT_DESIGNABLE}")
            item.setData(Qt.ItemDataRole.UserRole, name)
            item.setData(Qt.ItemDataRole.UserRole + 1, problem)
            if problem is not None:
                item.setForeground(QColor("#808080"))
                item.setToolTip(problem)
            self.gallery.addItem(item)
            if name in _THUMBNAILS:
                self._set_thumbnail(item, *_THUMBNAILS[name])
            else:
                missing.append(item)
        self.thumb_timer = QTimer(self, objectName="thumbnails", interval=THUMB_POLL_MS)
        self.thumb_timer.timeout.connect(self._next_thumbnail)
        if missing:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._thumb_pool = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                initializer=child_init,
            )
            for item in missing:
                name = item.data(Qt.ItemDataRole.UserRole)
                self._pending_thumbs.append(
                    (item, self._thumb_pool.submit(preset_thumbnail, name, THUMB))
                )
            self.thumb_timer.start()

    def _set_thumbnail(self, item: QListWidgetItem, image: QImage, tip: str) -> None:
        problem = item.data(Qt.ItemDataRole.UserRole + 1)
        if problem is not None:  # greyed: visibly not a choice that works today
            image = image.convertToFormat(QImage.Format.Format_Grayscale8)
            tip = f"{problem}\n\n{tip}"
        item.setIcon(QIcon(QPixmap.fromImage(image)))
        item.setToolTip(tip)

    def designable(self, name: str) -> bool:
        """Whether the gallery offers preset ``name`` as designable today."""
        item = self.preset_item(name)
        return item is not None and item.data(Qt.ItemDataRole.UserRole + 1) is None

    def mark_document_surface(self, spec: Any) -> None:
        """Mark the loaded document's preset in the gallery, or none for a typed one."""
        if isinstance(spec, str):
            self.select_preset(spec)
        else:
            self.gallery.clearSelection()

    def show_document_surface(self, spec: Any) -> None:
        """The loaded document's surface: mark its preset, show its expression."""
        if isinstance(spec, str):
            self.select_preset(spec)
            self.gallery_message.setText(GALLERY_HINT)  # an earlier refusal is over
            self.gallery_message.setToolTip("")
            try:
                spec_dict = workspace.preset_spec(spec)
            except Exception:  # noqa: BLE001 - an unknown preset never gets this far; stay quiet if so
                return
            self.expression.show_surface(spec_dict, f"preset {spec}")
        elif isinstance(spec, dict):
            self.gallery.clearSelection()
            drawn = spec.get("kind") == "revolution"
            self.expression.show_surface(spec, "drawn generatrix" if drawn else "typed surface")

    def show_refusal(self, text: str) -> None:
        """Say, in the tab the surface came from, why it was not loaded."""
        page = self.tabs.currentIndex()
        if page == 0:
            self.gallery_message.setText(f"<span style='color:#b00000'>{_esc(text)}"
                                         "</span>")
            self.gallery_message.setToolTip(text)
        elif page == 1:
            self.expression.show_refusal(text)
        else:
            self.profile_message.setText(f"<span style='color:#b00000'>{_esc(text)}"
                                         "</span>")

    def _next_thumbnail(self) -> None:
        """Collect the thumbnails the child has finished (never waits for one)."""
        still = []
        for item, future in self._pending_thumbs:
            if not future.done():
                still.append((item, future))
                continue
            name = item.data(Qt.ItemDataRole.UserRole)
            try:
                argb, tip = future.result()
                _THUMBNAILS[name] = (_argb_image(argb), tip)
                self._set_thumbnail(item, *_THUMBNAILS[name])
            except Exception as exc:  # noqa: BLE001 - a broken preset must not break the panel
                item.setToolTip(f"cannot load: {exc}")
        self._pending_thumbs = still
        if not still:
            self._stop_thumbnails()

    def _stop_thumbnails(self) -> None:
        self.thumb_timer.stop()
        self._pending_thumbs = []
        if self._thumb_pool is not None:
            self._thumb_pool.shutdown(wait=True, cancel_futures=True)
            self._thumb_pool = None

    def stop(self) -> None:
        """Stop background work (window closing)."""
        self._stop_thumbnails()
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
            curve = workspace.generatrix_curve(workspace.revolution_surface(profile))
        except workspace.SurfaceProblem as problem:
            self.profile.set_preview(None)
            self.profile_message.setText(f"<span style='color:#b00000'>{problem.message}</span>")
            self.apply_profile.setEnabled(False)
            return
        self.profile.set_preview(curve)
        self.profile_message.setText("")
        self.apply_profile.setEnabled(True)

    def _profile_apply(self) -> None:
        try:
            surface = workspace.revolution_surface(self.profile.profile())
        except workspace.SurfaceProblem as problem:
            self.profile_message.setText(f"<span style='color:#b00000'>{problem.message}</span>")
            return
        self.profile_message.setText("")
        self.surfaceChosen.emit(surface, "drawn generatrix")
