"""Undo commands: every edit of the design goes through the undo stack.

The design document is immutable plain data, so every command is the same
thing underneath: it remembers the document before and after and swaps them.
Consecutive moves of one sample point within one drag merge into a single
step (``mergeWith``), so undo puts the point back where the drag began.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtGui import QUndoCommand

from studio.gui.state import AppState

_MERGE_ID = 1001


class SetDocumentCommand(QUndoCommand):
    """Replace the state's document by ``after``; undo restores ``before``."""

    def __init__(self, state: AppState, after: Any, text: str, merge_key: Any = None) -> None:
        super().__init__(text)
        self._state = state
        self.before = state.document
        self.after = after
        self.merge_key = merge_key

    def redo(self) -> None:
        self._state.set_document(self.after)

    def undo(self) -> None:
        self._state.set_document(self.before)

    def id(self) -> int:
        return _MERGE_ID if self.merge_key is not None else -1

    def mergeWith(self, other: QUndoCommand) -> bool:
        if not isinstance(other, SetDocumentCommand) or other.merge_key != self.merge_key:
            return False
        self.after = other.after
        return True


def move_point_command(
    state: AppState, after: Any, point_name: str, drag_id: int
) -> SetDocumentCommand:
    """A sample point move; moves of the same point in the same drag merge."""
    return SetDocumentCommand(state, after, f"Move {point_name}", merge_key=("move", drag_id))
