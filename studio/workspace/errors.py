"""What the workspace raises: a typed surface, a design or a project file the
core refused, each with a message fit for a status bar or a dialog."""

from __future__ import annotations

import re


class SurfaceProblem(Exception):
    """A typed surface the core refused: which field, why, at which column."""

    def __init__(self, field: str, message: str, column: int | None = None) -> None:
        super().__init__(message)
        self.field = field
        self.message = message
        self.column = column


class DesignProblem(Exception):
    """A design that cannot be built (message from the design package)."""


class DocumentProblem(Exception):
    """A project file that cannot be read (malformed, newer format...)."""


def refusal_text(error: str) -> str:
    """A worker's error line without the module path of the studio's own problem
    class ("studio.design.errors.DesignProblem: …" -> "…"): a refusal is one plain
    line; an unexpected exception keeps its type name."""

    return re.sub(r"^studio(?:\.\w+)+:\s*", "", error.strip())


def is_refusal(exc: BaseException) -> bool:
    """Whether ``exc`` is the core or the workspace refusing the user's input
    (one plain line says it all) rather than a bug, whose traceback belongs in
    the log."""
    from studio.geometry.errors import StudioInputError

    return isinstance(exc, (StudioInputError, SurfaceProblem, DesignProblem, DocumentProblem))


def design_error() -> type[Exception]:
    """The design package's DesignError (imported late: the window starts
    before the core is loaded)."""
    from studio.design.errors import DesignError

    return DesignError
