"""Where the studio's data files are, in a source tree or a desktop bundle.

PyInstaller's bundle (packaging/studio.spec) copies ``presets/``, ``icons/``
and the user guide (``docs/``) under ``resources/`` in the folder it unpacks
the application to, ``sys._MEIPASS``: ``_internal/`` of the Linux/Windows
one-folder bundle, ``Contents/Frameworks`` of a macOS ``.app``. Elsewhere
the files sit in the repository's ``resources/``.
"""

from __future__ import annotations

import sys
from pathlib import Path


def resource_root() -> Path:
    """The folder holding ``presets/`` and ``icons/`` (and ``docs/`` in a bundle)."""
    if getattr(sys, "frozen", False):
        # _MEIPASS, not the executable's folder: PyInstaller 6 keeps the data
        # in _internal/ beside the executable, and in Frameworks/ in a .app
        return Path(getattr(sys, "_MEIPASS", Path(sys.executable).resolve().parent)) \
            / "resources"
    return Path(__file__).resolve().parents[2] / "resources"


def resource_path(*parts: str) -> Path:
    """A file under the resource root, e.g. ``resource_path("icons", "studio.svg")``."""
    return resource_root().joinpath(*parts)
