"""The one exception of the design package."""

from __future__ import annotations

from studio.geometry.errors import StudioInputError


class DesignError(StudioInputError, ValueError):
    """A design (or a project file) that cannot be built: the message names the problem."""
