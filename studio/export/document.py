"""Reading the JSON documents export works from: a design document
(``studio design --json``), a solve document (the design plus ``assembled`` and
``errors`` per ribbon) or an optimize result (the solve under ``solve`` and a
``history`` list).

Export reads only these plain documents, never the solver's internals, so it
keeps working while those change. Everything is converted once into the small
dataclasses below (mm, rad); the precursor lies in the YZ plane (X = 0), and 2D
drawings use (Y, Z) as their (x, y).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from studio.geometry.errors import StudioInputError

DESIGN_FORMAT = "buckle-studio-design"
#: largest coordinate, length or width accepted (mm): real designs are ~100 mm,
#: and the cut outlines' vertex count grows with the size (work and memory)
MAX_COORDINATE = 10_000.0


class DocumentError(StudioInputError, ValueError):
    """The document is not a design, solve or optimize result export can read."""


@dataclass(frozen=True)
class End:
    """One clamped ribbon end: where it is flat, where it goes, how it turns."""

    name: str  # "L" (S = 0) or "R" (S = Ls)
    S: float  # arc length of the end, mm
    target_point: np.ndarray  # (3,) mm
    precursor_point: np.ndarray  # (3,) mm, X = 0
    e1: np.ndarray  # (3,) target section normal at the end
    e2: np.ndarray  # (3,) target width direction at the end
    e3: np.ndarray  # (3,) target tangent at the end (direction of increasing S)
    E1: np.ndarray  # (3,) flat section normal at the end
    axis: np.ndarray | None = None  # (3,) unit rotation axis V (document's)
    incline: float | None = None  # rad, document's
    twist: float | None = None  # rad, document's
    rotation: np.ndarray | None = None  # (3,) rotation vector, rad


@dataclass(frozen=True)
class Ribbon:
    """One ribbon of the framework: flat precursor, target and (maybe) assembled shape."""

    index: int
    length: float  # Ls, mm
    thickness: float  # mm
    S: np.ndarray  # (m,) arc length samples, mm
    centroid: np.ndarray  # (m, 2) flat centroid line in (Y, Z), mm
    E2: np.ndarray  # (m, 2) flat in-plane width direction in (Y, Z)
    left: np.ndarray  # (k, 2) thick layer edge, mm
    right: np.ndarray  # (k, 2) thick layer edge, mm
    width: np.ndarray  # (m,) the thick layer's width w'(S) along the centroid, mm
    width_full: np.ndarray  # (m,) the full width w(S) (thin sandwich layer), mm
    target: np.ndarray  # (m, 3) target centroid line, mm
    ends: tuple[End, ...]
    assembled: np.ndarray | None = None  # (m', 3) assembled centroid line, mm
    errors: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Joint:
    """A rigid joint of the framework: the ribbon nodes it merges, the radius of
    the region around it where the design holds the widths (the joint region;
    None when the strategy gives no central fraction) and whether the strategy
    cuts that region as one solid piece."""

    name: str
    members: tuple[tuple[int, int], ...]  # (ribbon index, node index)
    radius: float | None = None  # mm of flat arc length
    solid: bool = False


#: strategies whose joint region is cut as one solid piece. The caged build
#: lets neighbouring cutting lines cross inside the joint radius ("the parts
#: inside are cut as one", studio.design.caged_build), so the cut must be solid
#: there; the central strategy's widths tile the circle at the joint (eq. 8),
#: so the union of its arms already is the joint and its cut stays as it was.
HUB_STRATEGIES = ("caged",)


@dataclass(frozen=True)
class Design:
    """The parts of a design document export needs."""

    name: str
    strategy: dict[str, Any]
    material: dict[str, Any]
    ribbons: tuple[Ribbon, ...]
    centre: np.ndarray  # (3,) the point O the radial release contracts to, mm
    sandwich: bool  # width variables in use: a thin full-width layer is cut too
    history: tuple[dict[str, Any], ...] = ()
    errors: dict[str, Any] = field(default_factory=dict)
    max_strain: float | None = None
    joints: tuple[Joint, ...] = ()
    #: what the cut parts need (narrowest width, strain, each bonded end's width
    #: against the wedge's), as studio.design.profile.manufacturing wrote it into
    #: a solve document; None when the document carries none (a design document)
    manufacturing: dict[str, Any] | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def solved(self) -> bool:
        return any(r.assembled is not None for r in self.ribbons)


def _arr(value: Any, what: str, ncols: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DocumentError(f"{what}: not numbers") from exc
    if ncols is not None and (a.ndim != 2 or a.shape[1] != ncols):
        raise DocumentError(f"{what}: expected rows of {ncols} numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DocumentError(f"{what}: contains non-finite numbers")
    if a.size and float(np.abs(a).max()) > MAX_COORDINATE:
        raise DocumentError(f"{what}: {float(np.abs(a).max()):.6g} mm is beyond the "
                            f"{MAX_COORDINATE:.0f} mm any cutter or printer takes")
    return a


def _yz(value: Any, what: str) -> np.ndarray:
    """Plane points as (Y, Z): 3-column rows are (X, Y, Z), 2-column rows are (Y, Z)."""
    a = _arr(value, what)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        raise DocumentError(f"{what}: expected rows of 2 or 3 numbers, got shape {a.shape}")
    return a[:, -2:].copy()


def _object(doc: dict[str, Any], key: str) -> dict[str, Any]:
    """doc[key] where it is an object, else an empty one (optional blocks)."""
    value = doc.get(key)
    return value if isinstance(value, dict) else {}


def _xyz(value: Any, what: str) -> np.ndarray:
    """Points as (X, Y, Z); 2-column rows are plane points (Y, Z) at X = 0."""
    a = _arr(value, what)
    if a.ndim == 1:
        a = a[None, :]
    if a.shape[-1] == 2:
        a = np.column_stack([np.zeros(len(a)), a])
    if a.ndim != 2 or a.shape[1] != 3:
        raise DocumentError(f"{what}: expected rows of 3 numbers, got shape {a.shape}")
    return a


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def unwrap(document: dict[str, Any]) -> tuple[dict[str, Any], tuple[dict[str, Any], ...]]:
    """The design-or-solve dict inside any of the three documents, and the history."""
    if not isinstance(document, dict):
        raise DocumentError("the document is not a JSON object")
    history: tuple[dict[str, Any], ...] = ()
    doc = document
    if "solve" in doc and isinstance(doc["solve"], dict):
        hist = doc.get("history")
        history = tuple(h for h in hist if isinstance(h, dict)) if isinstance(hist, list) else ()
        doc = doc["solve"]
    if "design" in doc and isinstance(doc["design"], dict) and "ribbons" not in doc:
        # a solve document that nests its design instead of extending it
        inner = dict(doc["design"])
        for key, val in doc.items():
            if key != "design":
                inner.setdefault(key, val)
        doc = inner
    if doc.get("format") == "buckle-studio-project":
        raise DocumentError(
            "this is a project file: export the design it describes "
            "(studio design FILE --json OUT, or studio solve) and export that"
        )
    if doc.get("format", DESIGN_FORMAT) != DESIGN_FORMAT and "ribbons" not in doc:
        raise DocumentError(f"unknown document format {doc.get('format')!r}")
    if not isinstance(doc.get("ribbons"), list) or not doc["ribbons"]:
        raise DocumentError("the document has no ribbons")
    return doc, history


def _width_full(rib: dict[str, Any], width: np.ndarray) -> np.ndarray:
    """The full width w(S) of eq. 8 (the thin layer's), if the document gives it apart."""
    for key in ("width_full", "w_full", "full_width"):
        if key in rib:
            return _arr(rib[key], key)
    prec = rib.get("precursor", {})
    for key in ("width_full", "w_full", "full_width"):
        if key in prec:
            return _arr(prec[key], key)
    wbar = rib.get("wbar", rib.get("width_factor", prec.get("wbar")))
    if wbar is not None:
        wb = _arr(wbar, "wbar")
        if wb.shape == width.shape and np.all(wb > 0):
            return width / wb
    return width


def _edge_width(left: np.ndarray, right: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """Width across the outline at each centroid sample (nearest-edge distance, mm)."""
    from scipy.spatial import cKDTree

    dl, _ = cKDTree(left).query(centroid)
    dr, _ = cKDTree(right).query(centroid)
    return dl + dr


def _end(e: dict[str, Any], rib: dict[str, Any], ribbon_what: str) -> End:
    name = str(e.get("name", "?"))
    what = f"{ribbon_what} end {name}"
    S_all = _arr(rib["S"], f"{ribbon_what} S")
    S = float(e.get("S", S_all[0] if name == "L" else S_all[-1]))
    node = e.get("node")
    if isinstance(node, int) and -len(S_all) <= node < len(S_all):
        k = node % len(S_all)  # the document's own sample of this end
    else:
        k = int(np.argmin(np.abs(S_all - S)))
    tgt = rib.get("target", {})
    prec = rib.get("precursor", {})

    def frame(src: dict[str, Any], key: str) -> np.ndarray:
        if key not in src:
            raise DocumentError(f"{ribbon_what}: missing {key}")
        v = _xyz(src[key], f"{ribbon_what} {key}")[k]
        if not float(np.linalg.norm(v)) > 1e-9:  # a wedge face needs a direction
            raise DocumentError(f"{what}: {key} is a zero vector")
        return _unit(v)

    def opt_vec(key: str) -> np.ndarray | None:
        return None if e.get(key) is None else _arr(e[key], f"{what} {key}").reshape(3)

    def opt_float(key: str) -> float | None:
        return None if e.get(key) is None else float(e[key])

    if "target_point" in e:
        tp = _xyz(e["target_point"], f"{what} target_point")[0]
    else:
        tp = _xyz(tgt["points"], f"{ribbon_what} target points")[k]
    if "precursor_point" in e:
        pp = _xyz(e["precursor_point"], f"{what} precursor_point")[0]
    else:
        pp = _xyz(prec["points"], f"{ribbon_what} precursor points")[k]
    e1, e2, e3 = frame(tgt, "e1"), frame(tgt, "e2"), frame(tgt, "e3")
    # a degenerate frame makes a flat wedge, which the mesh tools cannot build
    worst = max(abs(float(a @ b)) for a, b in ((e1, e2), (e1, e3), (e2, e3)))
    if worst > 1e-2:
        raise DocumentError(f"{what}: e1, e2, e3 are not orthonormal (largest |dot| "
                            f"{worst:.3g})")
    return End(
        name=name,
        S=S,
        target_point=tp,
        precursor_point=pp,
        e1=e1,
        e2=e2,
        e3=e3,
        E1=frame(prec, "E1"),
        axis=opt_vec("axis"),
        incline=opt_float("incline"),
        twist=opt_float("twist"),
        rotation=opt_vec("rotation"),
    )


def _checked_ribbon(i: int, rib: Any, default_thickness: Any) -> Ribbon:
    """_ribbon, with any malformed value (a number where a list belongs, a
    string for an index) turned into a DocumentError naming the ribbon: the
    document is user input, and a lookup on a wrong type is its fault."""
    if not isinstance(rib, dict):
        raise DocumentError(f"ribbons[{i}] must be an object, got {type(rib).__name__}")
    try:
        return _ribbon(rib, default_thickness)
    except DocumentError:
        raise
    except (KeyError, TypeError, AttributeError, IndexError, ValueError) as exc:
        detail = f"missing {exc.args[0]}" if isinstance(exc, KeyError) else str(exc)
        raise DocumentError(f"ribbons[{i}] is malformed: {detail.splitlines()[0]}") from None


def _ribbon(rib: dict[str, Any], default_thickness: float | None) -> Ribbon:
    idx = int(rib.get("index", 0))
    what = f"ribbon {idx}"
    try:
        prec = rib["precursor"]
        tgt = rib["target"]
        S = _arr(rib["S"], f"{what} S")
        centroid = _yz(prec["points"], f"{what} precursor points")
        outline = prec["outline"]
        left = _yz(outline["left"], f"{what} outline left")
        right = _yz(outline["right"], f"{what} outline right")
        target = _xyz(tgt["points"], f"{what} target points")
    except KeyError as exc:
        raise DocumentError(f"{what}: missing {exc.args[0]}") from exc
    if len(S) != len(centroid):
        raise DocumentError(f"{what}: S and precursor points differ in length")
    length = float(rib.get("length", S[-1] - S[0]))
    if len(S) < 2 or not np.all(np.diff(S) > 0):
        raise DocumentError(f"{what}: S must increase along the ribbon")
    if "E2" in prec:
        E2 = _yz(prec["E2"], f"{what} E2")
    else:
        t = np.gradient(centroid, S, axis=0)
        E2 = np.column_stack([-t[:, 1], t[:, 0]])
    norms = np.linalg.norm(E2, axis=1, keepdims=True)
    if not np.all(norms > 1e-12):
        raise DocumentError(f"{what}: the width direction E2 vanishes at node "
                            f"{int(np.argmin(norms))} (repeated precursor points?)")
    E2 = E2 / norms
    if "width" in rib and np.size(rib["width"]) == len(S):
        width = _arr(rib["width"], f"{what} width")
    else:
        width = _edge_width(left, right, centroid)
    thickness = rib.get("thickness", default_thickness)
    if thickness is None:
        thickness = length / 900.0  # DESIGN.md default
    assembled = None
    asm = rib.get("assembled")
    if isinstance(asm, dict) and asm.get("points") is not None:
        assembled = _xyz(asm["points"], f"{what} assembled points")
    ends = tuple(_end(e, rib, what) for e in rib.get("ends", []))
    if not ends and "ends" not in rib:
        # an empty list is a ribbon held only by its joints (the sliced
        # strategy's connector); load_design checks it is in one
        raise DocumentError(f"{what}: no ends")
    errors = _object(rib, "errors")
    return Ribbon(
        index=idx,
        length=length,
        thickness=float(thickness),
        S=S,
        centroid=centroid,
        E2=E2,
        left=left,
        right=right,
        width=width,
        width_full=_width_full(rib, width),
        target=target,
        ends=ends,
        assembled=assembled,
        errors=errors,
    )


def _uses_width_variables(doc: dict[str, Any], ribbons: tuple[Ribbon, ...]) -> bool:
    strat = doc.get("strategy")
    if isinstance(strat, dict):
        if strat.get("width_profile") is not None:
            return True  # a width profile narrows the ribbons as the two variables do
        for key in ("width_variables", "widths", "variable_width", "sandwich"):
            if key in strat:
                return bool(strat[key])
    # no word from the strategy: decide by the widths themselves
    return any(
        not np.allclose(r.width, r.width_full, rtol=1e-9, atol=1e-12) for r in ribbons
    )


def _find_max_strain(doc: Any) -> float | None:
    """The largest value under any key naming a maximum strain, anywhere in the document."""
    best: float | None = None
    stack = [doc]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            for key, val in node.items():
                if "strain" in key.lower() and isinstance(val, dict) and "max" in val:
                    val = val["max"]  # the solve document's {"per_element": [...], "max": m}
                    key = "max_strain"
                if "strain" in key.lower() and "max" in key.lower():
                    try:
                        v = float(val)
                    except (TypeError, ValueError):
                        v = None
                    if v is not None and np.isfinite(v):
                        best = v if best is None else max(best, v)
                elif isinstance(val, (dict, list)) and key not in ("points", "triads"):
                    stack.append(val)
        elif isinstance(node, list):
            stack.extend(x for x in node if isinstance(x, (dict, list)))
    return best


def _joints(doc: dict[str, Any], ribbons: tuple[Ribbon, ...], strategy: dict[str, Any],
            centre: np.ndarray) -> tuple[Joint, ...]:
    """The document's joints, members checked against its ribbons (a member
    whose ribbon is not in the document, e.g. one ribbon exported alone, is
    left out); the joint region's radius is the strategy's central fraction
    of the mean member length, over which the design holds the width."""
    raw = doc.get("joints")
    frac = strategy.get("central_fraction")
    fraction = (float(frac) if isinstance(frac, (int, float)) and not isinstance(frac, bool)
                and 0.0 < float(frac) < 0.5 else None)
    if not raw:
        # the central strategy's ribbons meet at O without a listed joint: the
        # node of each nearest O is where they meet (no hub, see HUB_STRATEGIES)
        if fraction is None:
            return ()
        c = centre[1:]
        at_o = tuple((r.index, int(np.argmin(np.linalg.norm(r.centroid - c, axis=1))))
                     for r in ribbons)
        return (Joint("O", at_o, fraction * float(np.mean([r.length for r in ribbons])),
                      False),)
    if not isinstance(raw, list):
        raise DocumentError(f"joints must be a list, got {type(raw).__name__}")
    by_index = {r.index: r for r in ribbons}
    out: list[Joint] = []
    for j, item in enumerate(raw):
        what = f"joints[{j}]"
        if not isinstance(item, dict) or not isinstance(item.get("members"), list):
            raise DocumentError(f"{what} must be an object with a members list")
        members: list[tuple[int, int]] = []
        for m in item["members"]:
            if not isinstance(m, dict):
                raise DocumentError(f"{what} members must be objects with ribbon and node")
            rib, node = m.get("ribbon"), m.get("node")
            if not (isinstance(rib, int) and isinstance(node, int)):
                raise DocumentError(f"{what} member ribbon and node must be integers, "
                                    f"got {rib!r}, {node!r}")
            if rib not in by_index:
                continue
            if not 0 <= node < len(by_index[rib].S):
                raise DocumentError(f"{what}: node {node} is not a node of ribbon {rib} "
                                    f"(0..{len(by_index[rib].S) - 1})")
            members.append((rib, node))
        if not members:
            continue
        radius = (fraction * float(np.mean([by_index[r].length for r, _ in members]))
                  if fraction is not None else None)
        solid = radius is not None and strategy.get("name") in HUB_STRATEGIES
        out.append(Joint(str(item.get("name", j)), tuple(members), radius, solid))
    return tuple(out)


def _manufacturing(doc: dict[str, Any]) -> dict[str, Any] | None:
    """The document's ``manufacturing`` block checked field by field (it is user
    input: a DocumentError names the field), or None when there is none."""
    m = doc.get("manufacturing")
    if m is None:
        return None
    if not isinstance(m, dict):
        raise DocumentError(f"manufacturing must be an object, got {type(m).__name__}")

    def number(v: Any, what: str, optional: bool = False) -> float | None:
        if v is None and optional:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise DocumentError(f"manufacturing.{what} must be a finite number, got {v!r}")
        return float(v)

    ends = m.get("ends", [])
    if not isinstance(ends, list):
        raise DocumentError("manufacturing.ends must be a list")
    out_ends = []
    for i, e in enumerate(ends):
        what = f"ends[{i}]"
        if not isinstance(e, dict):
            raise DocumentError(f"manufacturing.{what} must be an object")
        rib, name, ok = e.get("ribbon"), e.get("name"), e.get("wide_enough")
        if isinstance(rib, bool) or not isinstance(rib, int) or not isinstance(name, str) \
                or not isinstance(ok, bool):
            raise DocumentError(f"manufacturing.{what} needs an integer ribbon, a name and "
                                f"a boolean wide_enough, got {e!r}"[:200])
        out_ends.append({"ribbon": rib, "name": name, "width": number(e.get("width"),
                         f"{what}.width"), "wide_enough": ok})
    profile = m.get("width_profile")
    if profile is not None:
        if not isinstance(profile, list):
            raise DocumentError("manufacturing.width_profile must be a list or null")
        profile = [number(v, "width_profile[]") for v in profile]
    return {
        "min_width": number(m.get("min_width"), "min_width"),
        "min_width_setting": number(m.get("min_width_setting"), "min_width_setting", True),
        "width_profile": profile,
        "max_strain": number(m.get("max_strain"), "max_strain", True),
        "wedge_min_width": number(m.get("wedge_min_width"), "wedge_min_width"),
        "ends": out_ends,
    }


def load_design(document: dict[str, Any]) -> Design:
    """Parse a design, solve or optimize document into a :class:`Design`."""
    doc, history = unwrap(document)
    default_t = doc.get("thickness")
    ribbons = tuple(_checked_ribbon(i, r, default_t) for i, r in enumerate(doc["ribbons"]))
    surface = doc.get("surface")
    if isinstance(surface, dict):
        name = str(surface.get("name") or surface.get("preset") or surface.get("kind") or "design")
    elif isinstance(surface, str):
        name = surface
    else:
        name = "design"
    name = str(doc.get("name", name))
    centre = doc.get("centre", doc.get("center", [0.0, 0.0, 0.0]))
    raw_strategy = doc.get("strategy")
    strategy: dict[str, Any] = (raw_strategy if isinstance(raw_strategy, dict)
                                else {"name": raw_strategy})
    material = _object(doc, "material")
    errors = _object(doc, "errors")
    centre_xyz = _xyz(centre, "centre")[0]
    joints = _joints(doc, ribbons, strategy, centre_xyz)
    held = {r for j in joints for r, _ in j.members}
    for r in ribbons:
        if not r.ends and r.index not in held:
            raise DocumentError(f"ribbon {r.index}: no ends and in no joint")
    return Design(
        name=name,
        strategy=strategy,
        material=material,
        ribbons=ribbons,
        centre=centre_xyz,
        sandwich=_uses_width_variables(doc, ribbons),
        history=history,
        errors=errors,
        max_strain=_find_max_strain(doc),
        joints=joints,
        manufacturing=_manufacturing(doc),
        raw=doc,
    )
