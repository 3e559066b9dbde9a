"""The design document: everything a project file holds, and its JSON format.

    {"format": "buckle-studio-project", "version": 1,
     "surface": "<preset name>" | {surface spec},
     "strategy": {"name": "central", "n_ribbons": 8, "points": [[y, z], ...] | null,
                  "phi0": 1.5708, "central_fraction": 0.05,
                  "thickness": "Ls/900" | <mm>, "widths": [w1, w2] | null,
                  "release": "radial" | "frame",
                  "width_profile": [w-bar_0 (joint), ..., w-bar_k-1 (end)] (optional),
                  "min_width": <mm, default 0.5> (optional)},
     "material": {"E": 2500.0, "nu": 0.34},
     "mesh": {"elements": 60},
     "weights": {"w_C": 0.5, "w_e3": 0.25, "w_e1": 0.25}}

Loading checks every field and names the bad one by its path
("strategy.points[1]"); a file of a newer version is refused, never guessed.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from studio.design.errors import DesignError
from studio.design.fields import field as _field
from studio.design.fields import int_field as _int
from studio.design.fields import known_keys as _known_keys
from studio.design.fields import num as _num
from studio.design.fields import number as _number
from studio.design.fileio import FileError, decode_text, parse_json, read_json
from studio.design.limits import ELASTIC_STRAIN
from studio.design.material import Material
from studio.design.strategy import strategies, strategy_named
from studio.design.surfaces import resolve_surface
from studio.geometry.errors import shown

PROJECT_FORMAT = "buckle-studio-project"
PROJECT_VERSION = 1
DEFAULT_WEIGHTS = {"w_C": 0.5, "w_e3": 0.25, "w_e1": 0.25}


@dataclass(frozen=True)
class DesignDocument:
    """A project: the strategy design (with its surface, material and mesh) and
    the weights of the error measure (delta-bar = w_C dC + w_e3 de3* + w_e1 de1*)."""

    design: Any  # a strategy's design (CentralDesign, CagedDesign)
    weights: dict = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))

    def __post_init__(self) -> None:
        if getattr(self.design, "strategy", None) not in strategies():
            raise DesignError(
                f"design must be a strategy's design ({', '.join(strategies())}), got "
                f"{type(self.design).__name__}"
            )
        object.__setattr__(self, "weights", _weights(self.weights, "weights"))

    def __hash__(self) -> int:
        return hash((self.design, tuple(sorted(self.weights.items()))))

    @property
    def surface(self):
        """Preset name or surface spec."""
        return self.design.surface

    @property
    def material(self) -> Material:
        return self.design.material

    @property
    def elements(self) -> int:
        return self.design.elements

    def to_dict(self) -> dict:
        """The project as plain JSON data."""
        d = self.design
        strategy = d.variables()
        return {
            "format": PROJECT_FORMAT,
            "version": PROJECT_VERSION,
            "surface": d.surface,
            "strategy": strategy,
            "material": _material_dict(d.material),
            "mesh": {"elements": d.elements},
            "weights": dict(self.weights),
        }

    def to_json(self) -> str:
        """The project file's text."""
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, data: Any) -> DesignDocument:
        """Parse project data; DesignError naming the bad field's path."""
        if not isinstance(data, dict):
            raise DesignError("project file: the top level must be a JSON object")
        fmt = data.get("format")
        if fmt != PROJECT_FORMAT:
            raise DesignError(f"project file: format must be {PROJECT_FORMAT!r}, got {shown(fmt)}")
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise DesignError(f"project file: version must be an integer, got {shown(version)}")
        if version > PROJECT_VERSION:
            raise DesignError(
                f"project file: version {version} is newer than this studio reads "
                f"({PROJECT_VERSION}); update Buckle Studio"
            )
        if version < 1:
            raise DesignError(f"project file: version must be >= 1, got {version}")
        surface = _field(data, "surface", (str, dict), "surface")
        try:
            resolve_surface(surface)
        except DesignError as exc:
            raise DesignError(f"project file: surface: {exc}") from None
        strategy = _field(data, "strategy", dict, "strategy")
        name = _field(strategy, "name", str, "strategy.name")
        try:
            kind = strategy_named(name)
        except DesignError as exc:
            raise DesignError(f"project file: strategy.name: {exc}") from None
        material = _field(data, "material", dict, "material")
        mesh = _field(data, "mesh", dict, "mesh")
        # a misspelt optional key (elastic_strian) would silently keep its default
        _known_keys(material, ("E", "nu", "elastic_strain"), "material")
        _known_keys(mesh, ("elements",), "mesh")
        try:
            common = {
                "surface": surface,
                "material": Material(
                    E=_num(material, "E", "material.E"),
                    nu=_num(material, "nu", "material.nu"),
                    elastic_strain=_num(material, "elastic_strain", "material.elastic_strain")
                    if "elastic_strain" in material else ELASTIC_STRAIN,
                ),
                "elements": _int(mesh, "elements", "mesh.elements"),
            }
            design = kind.design_from_dict(strategy, common)
        except DesignError as exc:
            msg = str(exc)
            if not msg.startswith("project file"):
                # the design names its own fields; the file's reader wants their paths
                head = msg.split(" ", 1)[0].rstrip(":")
                msg = f"project file: {_PATHS.get(head, '')}{msg}"
            raise DesignError(msg) from None
        return cls(design=design, weights=_weights(data.get("weights", DEFAULT_WEIGHTS), "weights"))

    @classmethod
    def from_json(cls, text: str | bytes) -> DesignDocument:
        """Parse a project file's text (bytes: strict UTF-8); DesignError on bad
        JSON, nesting deeper than fileio.MAX_DEPTH or bad fields."""
        try:
            if isinstance(text, (bytes, bytearray)):
                text = decode_text(bytes(text), "project file")
            if not isinstance(text, str):
                raise DesignError(f"project file: expected text, got {type(text).__name__}")
            data = parse_json(text, "project file")
        except FileError as exc:
            raise DesignError(str(exc)) from None
        return cls.from_dict(data)


#: a design's field -> the prefix that makes it the file's path
_PATHS = {k: "strategy." for k in (
    "n_ribbons", "points", "phi0", "central_fraction", "thickness", "widths", "release",
    "width_profile", "min_width")}
_PATHS["elements"] = "mesh."


def _material_dict(m: Material) -> dict:
    out = {"E": m.E, "nu": m.nu}
    # written only when set, so the default's files stay what older studios read
    if m.elastic_strain != ELASTIC_STRAIN:
        out["elastic_strain"] = m.elastic_strain
    return out


def _weights(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise DesignError(f"project file: {path} must be an object, got {shown(value)}")
    unknown = set(value) - set(DEFAULT_WEIGHTS)
    if unknown:
        raise DesignError(f"project file: {path} has unknown keys {sorted(unknown)}")
    out = dict(DEFAULT_WEIGHTS)
    for k, v in value.items():
        out[k] = _number(v, f"{path}.{k}")
        if out[k] < 0.0:
            raise DesignError(f"project file: {path}.{k} must be >= 0, got {shown(v)}")
    if not sum(out.values()) > 0.0:
        raise DesignError(f"project file: {path} must not all be zero (delta-bar would be 0)")
    return out


def read_project(path: str | os.PathLike) -> DesignDocument:
    """The project file at ``path``: a regular file of at most fileio.MAX_BYTES,
    strict UTF-8, nested at most fileio.MAX_DEPTH. DesignError (one line naming
    the file and the problem) otherwise; the CLI and the GUI both read so."""
    name = os.fspath(path)
    try:
        data = read_json(name, "project file")
    except FileError as exc:
        raise DesignError(str(exc)) from None
    try:
        return DesignDocument.from_dict(data)
    except DesignError as exc:
        msg = str(exc)
        if msg.startswith("project file:"):
            msg = f"project file {name}:" + msg[len("project file:"):]
        raise DesignError(msg) from None


def load_source(source: str) -> DesignDocument:
    """The project file at ``source``, or the default design on the preset named so.

    DesignError for an unreadable or malformed file and an unknown preset
    (whose message lists the known names).
    """
    path = Path(source)
    # anything that exists (a FIFO and /dev/zero included) is read as a file, so
    # that read_project refuses it by name instead of "unknown preset"
    looks_like_file = (path.suffix.lower() == ".json" or os.sep in source
                       or (os.path.lexists(source) and not path.is_dir()))
    if looks_like_file:
        return read_project(path)
    resolve_surface(source)  # unknown presets fail here, naming the known ones
    return DesignDocument(design=default_design(source))


def default_design(source):
    """The default design on a preset name or surface spec: the preset's own
    strategy ("strategy" in its file), else the central one."""
    name = "central"
    if isinstance(source, str):
        from studio.geometry.presets import preset_info

        name = preset_info(source).strategy
    return strategy_named(name).default_design(source)
