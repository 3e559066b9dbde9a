"""The surfaces of the paper as presets: one JSON file each in resources/presets.

A preset file holds the paper's metadata and a surface spec::

    {"name": "hemisphere", "title": ..., "equation": 13, "equation_text": ...,
     "strategy": "central" | "caged" | "general",
     "paper_error": {"value": 0.04, "bound": "=" | "<", "note": ...},
     "surface": {"kind": "implicit", ...},   # see studio.geometry.spec
     "notes": ...}

The folder is ``<repo>/resources/presets`` next to the ``studio`` package
(editable install); ``STUDIO_PRESETS`` overrides it, and a frozen bundle looks
in ``<bundle>/resources/presets``.
"""

from __future__ import annotations

import functools
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from studio.geometry.errors import shown
from studio.geometry.spec import surface_from_spec
from studio.geometry.surface import Surface, SurfaceError

STRATEGIES = ("central", "caged", "general")


class PresetError(SurfaceError, LookupError):
    """An unknown or malformed preset."""


@dataclass(frozen=True)
class PaperError:
    """The paper's reported mean error delta-bar: ``value`` with ``bound``
    '=' (reported) or '<' (an upper bound)."""

    value: float
    bound: str = "="
    note: str = ""

    def __str__(self) -> str:
        return f"{'< ' if self.bound == '<' else ''}{100 * self.value:.2f} %"


@dataclass(frozen=True)
class PresetInfo:
    name: str
    title: str
    equation: int
    equation_text: str
    strategy: str
    paper_error: PaperError
    kind: str
    scale: float
    spec: dict = field(repr=False)
    notes: str = ""
    #: the preset's default design variables (e.g. a caged layout's phi0)
    design: dict = field(default_factory=dict, repr=False)
    path: Path | None = None


def presets_dir() -> Path:
    """The folder holding the preset JSON files."""
    candidates = []
    if os.environ.get("STUDIO_PRESETS"):
        candidates.append(Path(os.environ["STUDIO_PRESETS"]))
    candidates.append(Path(__file__).resolve().parents[2] / "resources" / "presets")
    if getattr(sys, "frozen", False) and hasattr(sys, "_MEIPASS"):
        candidates.append(Path(sys._MEIPASS) / "resources" / "presets")
    for c in candidates:
        if c.is_dir():
            return c
    raise PresetError(
        "the preset folder is missing (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); set STUDIO_PRESETS to a folder of preset JSON files"
    )


def _parse(path: Path) -> PresetInfo:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise PresetError(f"cannot read preset {path.name}: {exc}") from None
    try:
        err = data["paper_error"]
        info = PresetInfo(
            name=str(data["name"]),
            title=str(data["title"]),
            equation=int(data["equation"]),
            equation_text=str(data["equation_text"]),
            strategy=str(data["strategy"]),
            paper_error=PaperError(
                float(err["value"]), str(err.get("bound", "=")), str(err.get("note", ""))
            ),
            kind=str(data["surface"]["kind"]),
            scale=float(data["surface"].get("scale", 1.0)),
            spec=dict(data["surface"]),
            notes=str(data.get("notes", "")),
            design=dict(data.get("design", {})),
            path=path,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PresetError(f"preset {path.name} is malformed: {exc!r}") from None
    if info.strategy not in STRATEGIES:
        raise PresetError(
            f"preset {path.name}: strategy {info.strategy!r} is not one of {STRATEGIES}"
        )
    if info.paper_error.bound not in ("=", "<"):
        raise PresetError(f"preset {path.name}: paper_error bound must be '=' or '<'")
    if info.name != path.stem:
        raise PresetError(
            f"preset {path.name} is named {info.name!r}; the file must be {info.name}.json"
        )
    return info


@functools.lru_cache(maxsize=4)
def _load_all(folder: Path) -> dict[str, PresetInfo]:
    infos = [_parse(p) for p in sorted(folder.glob("*.json"))]
    infos.sort(key=lambda i: (i.equation, i.name))
    return {i.name: i for i in infos}


def _all() -> dict[str, PresetInfo]:
    return _load_all(presets_dir())


def list_presets() -> list[PresetInfo]:
    """Every preset, in the paper's equation order."""
    return list(_all().values())


def preset_names() -> list[str]:
    return list(_all())


def preset_info(name: str) -> PresetInfo:
    """The metadata of one preset; PresetError listing the known names if unknown."""
    presets = _all()
    if name not in presets:
        raise PresetError(f"unknown preset {shown(name)} (known: {', '.join(presets)})")
    return presets[name]


def load_preset(name: str, scale: float | None = None) -> Surface:
    """The surface of a preset, in mm; ``scale`` (mm per equation unit)
    overrides the preset's."""
    info = preset_info(name)
    spec = dict(info.spec)
    if scale is not None:
        spec["scale"] = scale
    spec.setdefault("name", info.name)
    return surface_from_spec(spec)
