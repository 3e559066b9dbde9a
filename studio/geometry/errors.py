"""The one base of every refusal of user input by the compute core.

Kept free of imports so that any layer (geometry, design, mechanics,
assembly, optimize, export, cli, gui) can derive from it or catch it: a
caller that catches ``StudioInputError`` gets every failure the core raises
on a bad surface, design, document or solve, each with a one-line message
that names the field or token at fault. Anything else escaping the core is a
bug, not the user's input.
"""


class StudioInputError(Exception):
    """The user's input cannot be used; ``str(err)`` is one line naming the field or token."""


def shown(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for quoting user input in a
    one-line message (a 100,000-character name must not become the message)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
