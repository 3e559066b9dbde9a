"""The document the studio edits: made on a surface, its sample points moved,
its settings changed, read and written as project files. Documents are
immutable; every edit returns a new one."""

from __future__ import annotations

import dataclasses
import json
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from studio.workspace.errors import DesignProblem, DocumentProblem, design_error
from studio.workspace.model import DesignSettings
from studio.workspace.surfaces import remember, resolve, spec_key, strategy_for, surface_spec

if TYPE_CHECKING:
    pass


def design_of(doc: Any):
    """The strategy design inside a document (the document itself for a bare design)."""
    return getattr(doc, "design", doc)


def with_design(doc: Any, design: Any) -> Any:
    if doc is design_of(doc):
        return design
    return dataclasses.replace(doc, design=design)


def strategy_of(design: Any):
    from studio.design.strategy import strategy_of

    return strategy_of(design)


def as_document(doc: Any) -> Any:
    from studio.design.document import DesignDocument

    return doc if isinstance(doc, DesignDocument) else DesignDocument(design=doc)


def strategy_name(doc: Any) -> str:
    """The name of the document's strategy ("central", "caged")."""
    return str(getattr(design_of(doc), "strategy", ""))


def new_document(surface_spec_value: Any) -> Any:
    """The default document on a surface (preset name or spec), of the strategy
    that designs it (see _strategy_for)."""
    from studio.design.document import DesignDocument
    from studio.design.strategy import strategy_named

    try:
        strategy = strategy_named(strategy_for(surface_spec_value))
        return DesignDocument(design=strategy.default_design(surface_spec_value))
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc


def preset_document(name: str) -> Any:
    return new_document(name)


def surface_key(doc: Any) -> str:
    """A value that changes exactly when the document's surface changes."""
    return "" if doc is None else spec_key(design_of(doc).surface)


def surface_of(doc: Any):
    return resolve(design_of(doc).surface)


def surface_spec_of(doc: Any) -> Any:
    """The document's surface as stored: a preset name or a spec dict."""
    return design_of(doc).surface


def point_inside(doc: Any, y: float, z: float) -> bool:
    """Whether (y, z) mm lies in the document's domain D (closed)."""
    domain = surface_of(doc).domain
    if bool(np.all(domain.contains(y, z))):
        return True
    cy, cz = domain.clamp(y, z)  # on the boundary counts as inside
    return bool(abs(float(cy) - y) + abs(float(cz) - z) < 1e-9)


#: settings a design keeps when its surface (and perhaps its strategy) changes
_KEPT_SETTINGS = ("material", "thickness", "n_ribbons", "central_fraction", "elements",
                  "release")


def with_surface(doc: Any, surface: Any) -> Any:
    """The document on another surface (a Surface or a preset name), with the
    default sample points of the strategy that designs it and the design
    settings of the document (material, thickness, ribbons, mesh)."""
    if isinstance(surface, str):
        resolve(surface)  # an unknown preset fails here
        spec = surface
    else:
        spec = surface_spec(surface)
        if spec is None:
            raise DesignProblem("this surface cannot be stored in a project (no spec)")
        remember(spec, surface)  # the typed surface is already compiled: keep it
    design = design_of(doc)
    from studio.design.strategy import strategy_named

    try:
        name = strategy_for(spec, design.n_ribbons)
        if name == "central" and design.strategy == "central":
            # phi0 and the rest of the central design carry over, as always
            new = dataclasses.replace(design, surface=spec, points=None, widths=None)
        else:
            fresh = strategy_named(name).default_design(spec)
            # fields only: a sliced design's n_ribbons is a property (slices + 1)
            fields = {f.name for f in dataclasses.fields(fresh)}
            new = dataclasses.replace(fresh, **{k: getattr(design, k) for k in _KEPT_SETTINGS
                                                if k in fields and hasattr(design, k)})
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return with_design(doc, new)


@dataclass(frozen=True)
class SamplePoints:
    """The strategy's handles as the layout shows them (every ribbon's).

    ``keys`` are the strategy's own names (``move_handle`` takes them);
    ``names`` what the designer reads: the same, except the central
    strategy's reflections -A.. which the studio has always called B...
    ``kinds`` "end" (slides along the boundary of D) or "inner";
    ``partners[i]`` the indices of the handles that move with handle i.
    """

    points: np.ndarray  # (P, 2) mm
    names: list[str]
    movable: list[bool]
    keys: list[str] = dataclasses.field(default_factory=list)
    kinds: list[str] = dataclasses.field(default_factory=list)
    partners: list[tuple[int, ...]] = dataclasses.field(default_factory=list)
    ribbons: list[int] = dataclasses.field(default_factory=list)


def _shown_name(name: str) -> str:
    return "B" + name[2:] if name.startswith("-A") else name


#: the last documents' handles (a drag asks for them at every mouse move, and a
#: caged layout's handles cost tens of ms): (document, SamplePoints), newest last
_points_memo: list[tuple[Any, SamplePoints]] = []
_points_lock = threading.Lock()  # the live worker asks for handles too


_POINTS_MEMO_SIZE = 8


def sample_points(doc: Any) -> SamplePoints:
    """Every handle of the document's strategy, in the strategy's order."""
    with _points_lock:
        for known, pts in _points_memo:
            if known is doc:  # documents are immutable: the same object, the same handles
                return pts
    pts = _sample_points(doc)
    with _points_lock:
        _points_memo.append((doc, pts))
        del _points_memo[:-_POINTS_MEMO_SIZE]
    return pts


def _sample_points(doc: Any) -> SamplePoints:
    design = design_of(doc)
    surface = surface_of(doc)
    handles = strategy_of(design).handles(design, surface)
    keys = [h.name for h in handles]
    at = {k: i for i, k in enumerate(keys)}
    return SamplePoints(
        points=np.array([h.position for h in handles], dtype=float).reshape(-1, 2),
        names=[_shown_name(k) for k in keys],
        movable=[bool(h.free) for h in handles],
        keys=keys,
        kinds=[h.kind for h in handles],
        partners=[tuple(at[p] for p in h.partners if p in at) for h in handles],
        ribbons=[int(h.ribbon) for h in handles],
    )


def with_point(doc: Any, index: int, y: float, z: float) -> Any:
    """The document with handle ``index`` (of sample_points) moved to (y, z) mm,
    its symmetry partners with it (an end handle lands on the boundary of D)."""
    design = design_of(doc)
    surface = surface_of(doc)
    strategy = strategy_of(design)
    pts = sample_points(doc)
    if not 0 <= index < len(pts.keys):
        raise DesignProblem(f"the {strategy.name} strategy has no sample point {index}")
    if not pts.movable[index]:
        fixed = ", ".join(n for n, m in zip(pts.names, pts.movable, strict=True) if not m)
        raise DesignProblem(f"{fixed} are fixed in the {strategy.name} strategy")
    try:
        new = strategy.move_handle(design, surface, pts.keys[index], (float(y), float(z)))
    except (design_error(), ValueError) as exc:
        raise DesignProblem(str(exc)) from exc
    return with_design(doc, new)


def settings_of(doc: Any) -> DesignSettings:
    design = design_of(doc)
    rule = design.thickness
    weights = getattr(doc, "weights", None) or {}
    w = {k: float(weights[k]) for k in ("w_C", "w_e3", "w_e1") if k in weights}
    if isinstance(rule, str):
        ratio = float(rule.split("/", 1)[1])
        thickness = dict(thickness_rule="ratio", thickness_ratio=ratio)
    else:
        thickness = dict(thickness_rule="fixed", thickness=float(rule))
    return DesignSettings(
        E=float(design.material.E), nu=float(design.material.nu), **thickness,
        n_ribbons=int(design.n_ribbons), central_fraction=float(design.central_fraction),
        elements=int(design.elements), **w,
    )


def with_settings(doc: Any, s: DesignSettings) -> Any:
    design = design_of(doc)
    thickness = f"Ls/{s.thickness_ratio:g}" if s.thickness_rule == "ratio" else float(s.thickness)
    layout: dict[str, Any] = {}
    if int(s.n_ribbons) != int(design.n_ribbons) and getattr(design, "cuts", None) is not None:
        # a caged layout holds every ribbon's cutting lines: another n starts
        # from the straight default layout (widths per ribbon go with it)
        layout = {"cuts": None, "widths": None}
    # a sliced design's ribbons are its slices and the connector: the dialog's
    # count sets the slices
    count = ({"n_slices": int(s.n_ribbons) - 1} if design.strategy == "sliced"
             else {"n_ribbons": int(s.n_ribbons)})
    try:
        new = dataclasses.replace(
            # replace, not rebuild: fields the dialog does not show (the elastic
            # strain limit) keep the document's values
            design, material=dataclasses.replace(design.material, E=s.E, nu=s.nu),
            thickness=thickness, central_fraction=float(s.central_fraction),
            elements=int(s.elements), **count, **layout,
        )
        out = with_design(doc, new)
        if hasattr(out, "weights"):
            out = dataclasses.replace(out, weights={"w_C": s.w_C, "w_e3": s.w_e3, "w_e1": s.w_e1})
    except design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return out


def document_to_json(doc: Any) -> str:
    return doc.to_json()


def document_from_json(text: str) -> Any:
    from studio.design.document import DesignDocument

    try:
        return DesignDocument.from_json(text)
    except (design_error(), ValueError, KeyError, TypeError) as exc:
        raise DocumentProblem(str(exc)) from exc


def read_document(path: Path) -> Any:
    """The project file at ``path``, read as the command line reads it: a
    regular file only (a FIFO or /dev/zero would block the window), bounded
    in size and depth, strict UTF-8. DocumentProblem names what is wrong."""
    from studio.design.document import read_project

    try:
        return read_project(path)
    except (design_error(), ValueError, KeyError, TypeError) as exc:
        raise DocumentProblem(str(exc)) from exc


def documents_equal(a: Any, b: Any) -> bool:
    """Same design (compared through the file format, the thing that matters)."""
    return json.loads(document_to_json(a)) == json.loads(document_to_json(b))
