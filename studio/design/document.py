"""The design document: everything a project file holds, and its JSON format.

    {"format": "buckle-studio-project", "version": 1,
     "surface": "<preset name>" | {surface spec},
     "strategy": {"name": "central", "n_ribbons": 8, "points": [[y, z], ...] | null,
                  "phi0": 1.5708, "central_fraction": 0.05,
                  "thickness": "Ls/900" | <mm>, "widths": [w1, w2] | null,
                  "release": "radial" | "frame"},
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

from studio.design.central import CentralDesign
from studio.design.errors import DesignError
from studio.design.fileio import FileError, decode_text, parse_json, read_json
from studio.design.limits import ELASTIC_STRAIN, MAX_POINTS, finite_number
from studio.design.material import Material
from studio.design.surfaces import resolve_surface
from studio.geometry.errors import shown

PROJECT_FORMAT = "buckle-studio-project"
PROJECT_VERSION = 1
DEFAULT_WEIGHTS = {"w_C": 0.5, "w_e3": 0.25, "w_e1": 0.25}


@dataclass(frozen=True)
class DesignDocument:
    """A project: the strategy design (with its surface, material and mesh) and
    the weights of the error measure (delta-bar = w_C dC + w_e3 de3* + w_e1 de1*)."""

    design: CentralDesign
    weights: dict = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))

    def __post_init__(self) -> None:
        if not isinstance(self.design, CentralDesign):
            raise DesignError(f"design must be a CentralDesign, got {type(self.design).__name__}")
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
        if name != "central":
            raise DesignError(
                f"project file: strategy.name {shown(name)} is not supported (central)"
            )
        material = _field(data, "material", dict, "material")
        mesh = _field(data, "mesh", dict, "mesh")
        # a misspelt optional key (elastic_strian) would silently keep its default
        _known_keys(strategy, _STRATEGY_KEYS, "strategy")
        _known_keys(material, ("E", "nu", "elastic_strain"), "material")
        _known_keys(mesh, ("elements",), "mesh")
        try:
            design = CentralDesign(
                surface=surface,
                n_ribbons=_int(strategy, "n_ribbons", "strategy.n_ribbons"),
                points=_points(strategy.get("points", None), "strategy.points"),
                phi0=_num(strategy, "phi0", "strategy.phi0"),
                central_fraction=_num(strategy, "central_fraction", "strategy.central_fraction"),
                thickness=_thickness(strategy, "strategy.thickness"),
                widths=_widths(strategy.get("widths", None), "strategy.widths"),
                material=Material(
                    E=_num(material, "E", "material.E"),
                    nu=_num(material, "nu", "material.nu"),
                    elastic_strain=_num(material, "elastic_strain", "material.elastic_strain")
                    if "elastic_strain" in material else ELASTIC_STRAIN,
                ),
                elements=_int(mesh, "elements", "mesh.elements"),
                release=_field(strategy, "release", str, "strategy.release")
                if "release" in strategy else "radial",
            )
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


#: the largest integer a field may hold before its range is even checked
_MAX_INT = 2**31
#: a design's field -> the prefix that makes it the file's path
_PATHS = {k: "strategy." for k in (
    "n_ribbons", "points", "phi0", "central_fraction", "thickness", "widths", "release")}
_PATHS["elements"] = "mesh."


_STRATEGY_KEYS = (
    "name", "n_ribbons", "points", "phi0", "central_fraction", "thickness", "widths", "release")


def _known_keys(obj: dict, known, path: str) -> None:
    unknown = sorted(str(k) for k in set(obj) - set(known))
    if unknown:
        names = ", ".join(shown(k, 30) for k in unknown[:5])
        more = f", ... ({len(unknown)} in all)" if len(unknown) > 5 else ""
        raise DesignError(
            f"project file: {path} has unknown key(s) {names}{more} (known: {', '.join(known)})"
        )


def _material_dict(m: Material) -> dict:
    out = {"E": m.E, "nu": m.nu}
    # written only when set, so the default's files stay what older studios read
    if m.elastic_strain != ELASTIC_STRAIN:
        out["elastic_strain"] = m.elastic_strain
    return out


def _field(obj: dict, key: str, types, path: str):
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj[key]
    if not isinstance(value, types) or isinstance(value, bool):
        kinds = types if isinstance(types, tuple) else (types,)
        names = " or ".join({str: "a string", dict: "an object", list: "a list"}.get(t, t.__name__)
                            for t in kinds)
        raise DesignError(f"project file: {path} must be {names}, got {shown(value)}")
    return value


def _num(obj: dict, key: str, path: str) -> float:
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    return _number(obj[key], path)


def _number(value, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"project file: {path} must be a finite number, got {shown(value)}")
    try:
        return finite_number(value, path)
    except DesignError as exc:
        raise DesignError(f"project file: {path} must be a finite number, "
                          f"{str(exc).split(', ', 1)[-1]}") from None


def _int(obj: dict, key: str, path: str) -> int:
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise DesignError(f"project file: {path} must be an integer, got {shown(value)}")
    if abs(value) > _MAX_INT:
        raise DesignError(f"project file: {path} must be a small integer, got one of "
                          f"{value.bit_length()} bits")
    return value


def _points(value, path: str):
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise DesignError(
            f"project file: {path} must be a list of [y, z] or null, got {shown(value)}"
        )
    if len(value) > MAX_POINTS:
        raise DesignError(
            f"project file: {path} has {len(value)} sample points, at most {MAX_POINTS}"
        )
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise DesignError(f"project file: {path}[{i}] must be [y, z], got {shown(p)}")
        out.append((_number(p[0], f"{path}[{i}][0]"), _number(p[1], f"{path}[{i}][1]")))
    return tuple(out)


def _thickness(obj: dict, path: str):
    if "thickness" not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj["thickness"]
    if isinstance(value, str):
        return value
    return _number(value, path)


def _widths(value, path: str):
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2:
        raise DesignError(f"project file: {path} must be [w1, w2] or null, got {shown(value)}")
    return (_number(value[0], f"{path}[0]"), _number(value[1], f"{path}[1]"))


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
    return DesignDocument(design=CentralDesign(surface=source))
