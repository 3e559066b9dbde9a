"""The one exception of the design package."""

from __future__ import annotations


class DesignError(ValueError):
    """A design (or a project file) that cannot be built: the message names the problem."""
