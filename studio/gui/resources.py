"""Where the studio's data files are, in a source tree, a wheel or a bundle.

PyInstaller's one-folder bundle unpacks data next to the executable and sets
``sys._MEIPASS``; elsewhere the files sit in the repository's ``resources/``.
"""

from __future__ import annotations

import sys
from pathlib import Path


def resource_root() -> Path:
    """The folder holding ``presets/`` and ``icons/``."""
    bundle = getattr(sys, "_MEIPASS", None)
    if bundle is not None:
        return Path(bundle) / "resources"
    return Path(__file__).resolve().parents[2] / "resources"


def resource_path(*parts: str) -> Path:
    """A file under the resource root, e.g. ``resource_path("icons", "studio.svg")``."""
    return resource_root().joinpath(*parts)
