"""The window's one doorway into the headless core.

Every call the GUI makes into studio.geometry, studio.design, studio.assembly,
studio.optimize and studio.export goes through here, and comes back as plain
arrays and small dataclasses the views draw. The GUI adds no physics or
geometry of its own.

The document the window edits is the design package's document. Errors of
the core are translated into three GUI-side exceptions with a message fit
for a status bar or a dialog: :class:`SurfaceProblem` (typed surfaces),
:class:`DesignProblem` (designs that cannot be built) and
:class:`DocumentProblem` (project files that cannot be read).
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from studio.gui.model import DesignSettings, RibbonDraw, WedgeDraw

DEFAULT_PRESET = "hemisphere"
GRID_N = 48  # surface drawing grid


class SurfaceProblem(Exception):
    """A typed surface the core refused: which field, why, at which column."""

    def __init__(self, field: str, message: str, column: int | None = None) -> None:
        super().__init__(message)
        self.field = field
        self.message = message
        self.column = column


class DesignProblem(Exception):
    """A design that cannot be built (message from the design package)."""


class DocumentProblem(Exception):
    """A project file that cannot be read (malformed, newer format...)."""


# ---------------------------------------------------------------------------
# surfaces

_surface_cache: dict[str, Any] = {}
_cache_lock = threading.Lock()  # the live worker resolves surfaces too


def _spec_key(spec: Any) -> str:
    return spec if isinstance(spec, str) else json.dumps(spec, sort_keys=True, default=str)


def resolve(spec: Any):
    """The geometry Surface of a preset name or spec (cached: surfaces are immutable)."""
    key = _spec_key(spec)
    with _cache_lock:
        surface = _surface_cache.get(key)
    if surface is None:
        from studio.design.errors import DesignError
        from studio.design.surfaces import resolve_surface

        try:
            surface = resolve_surface(spec)
        except DesignError as exc:
            raise DesignProblem(str(exc)) from exc
        with _cache_lock:
            _surface_cache[key] = surface
    return surface


def preset_names() -> list[str]:
    from studio.geometry.presets import preset_names as names

    return list(names())


def preset_surface(name: str):
    return resolve(name)


def preset_description(name: str) -> str:
    from studio.geometry.presets import preset_info

    info = preset_info(name)
    return f"{info.title}\n{info.equation_text} (eq. {info.equation})"


#: the fields of each typed form: (spec key, label, default text)
EXPRESSION_DEFAULTS: dict[str, list[tuple[str, str, str]]] = {
    "implicit": [
        ("F", "F(x, y, z) = 0", "x^2 + y^2 + z^2 - 25^2"),
        ("side", "side condition", "x > 0"),
    ],
    "explicit": [
        ("f", "x = f(y, z)", "20 - (y^2 + z^2)/30"),
        ("y_range", "y range (mm)", "-24, 24"),
        ("z_range", "z range (mm)", "-24, 24"),
    ],
    "parametric": [
        ("x", "x(α, β)", "25*cos(alpha)"),
        ("y", "y(α, β)", "25*sin(alpha)*cos(beta)"),
        ("z", "z(α, β)", "25*sin(alpha)*sin(beta)"),
        ("alpha_range", "α range", "0, pi/2"),
        ("beta_range", "β range", "0, 2*pi"),
    ],
}

#: variables of each expression field (fields not listed are not expressions)
_FIELD_VARIABLES = {
    ("implicit", "F"): ("x", "y", "z"),
    ("explicit", "f"): ("y", "z"),
    ("parametric", "x"): ("alpha", "beta"),
    ("parametric", "y"): ("alpha", "beta"),
    ("parametric", "z"): ("alpha", "beta"),
}


def typed_surface(kind: str, fields: dict[str, str]):
    """A surface from the expression editor's fields (raises SurfaceProblem).

    Each expression field is compiled alone first (the core's compiler), so a
    message names the field and the column in what the designer typed.
    """
    from studio.geometry.expr import ExpressionError, compile_expression

    spec: dict[str, Any] = {"kind": kind}
    for name, text in fields.items():
        text = text.strip()
        variables = _FIELD_VARIABLES.get((kind, name))
        if variables is not None:
            try:
                compile_expression(text, variables)
            except ExpressionError as exc:
                raise SurfaceProblem(name, exc.message, exc.column) from exc
            spec[name] = text
        elif name.endswith("_range"):
            parts = [p.strip() for p in text.split(",")]
            if len(parts) != 2 or not all(parts):
                raise SurfaceProblem(name, "a range is two values: low, high")
            spec[name] = parts
        else:
            spec[name] = text
    return _build_surface(spec, first_field=next(iter(fields)))


def revolution_surface(profile: np.ndarray):
    """A surface of revolution from the drawn generatrix (ρ, x) control points."""
    spec = {"kind": "revolution", "control_points": np.asarray(profile, float).tolist()}
    return _build_surface(spec, first_field="control_points")


def generatrix_curve(surface, n: int = 80) -> np.ndarray:
    """(ρ, x) samples of a surface of revolution's generatrix, from its lift
    along the +Y ray from the centre (the core's spline, not the polygon)."""
    c = np.asarray(surface.domain.center, dtype=float)
    rim = np.asarray(surface.rim_point(0.0), dtype=float)
    R = float(np.hypot(*(rim - c)))
    rho = np.linspace(0.0, R, n)
    with np.errstate(all="ignore"):
        x = np.asarray(surface.lift(c[0] + rho, np.full(n, c[1])), dtype=float)
    ok = np.isfinite(x)
    return np.column_stack([rho[ok], x[ok]])


def _build_surface(spec: dict, first_field: str):
    from studio.geometry.expr import ExpressionError
    from studio.geometry.spec import surface_from_spec
    from studio.geometry.surface import SurfaceError

    fields = [k for k in spec if k != "kind"]
    try:
        surface = surface_from_spec(spec)
        surface.domain  # noqa: B018 -- an unusable domain should fail here, not later
    except ExpressionError as exc:
        raise SurfaceProblem(_field_named(str(exc), fields, first_field), exc.message,
                             exc.column) from exc
    except (SurfaceError, ValueError, KeyError, TypeError, ArithmeticError) as exc:
        raise SurfaceProblem(_field_named(str(exc), fields, first_field), str(exc)) from exc
    return surface


def _field_named(message: str, fields: list[str], default: str) -> str:
    """The field a core message is about (it quotes spec keys), else ``default``."""
    for name in fields:
        if f"'{name}'" in message or f"{name} " in message.split(":")[0]:
            return name
    if "side" in fields and "side condition" in message:
        return "side"
    return default


def surface_spec(surface) -> Any:
    spec = getattr(surface, "spec", None)
    return spec() if callable(spec) else spec


def surface_grid(spec_or_surface: Any, n: int = GRID_N):
    """(X, Y, Z) drawing grid of the surface (NaN outside D)."""
    surface = _as_surface(spec_or_surface)
    return surface.grid(n)


def domain_drawing(spec_or_surface: Any):
    """(boundary (M, 2), clamp callback) of the surface's domain D."""
    surface = _as_surface(spec_or_surface)
    domain = surface.domain

    def clamp(y: float, z: float) -> tuple[float, float, bool]:
        cy, cz = domain.clamp(y, z)
        cy, cz = float(cy), float(cz)
        return cy, cz, (abs(cy - y) + abs(cz - z)) > 1e-9

    return np.asarray(domain.boundary, dtype=float), clamp


def rim_snap(spec_or_surface: Any):
    """snap(y, z) -> (y, z) mm: the point of the boundary of D on the ray from
    D's centre through (y, z), where an end handle (A, D) of a caged ribbon lives."""
    from studio.design.surfaces import rim_points

    surface = _as_surface(spec_or_surface)
    c = np.asarray(surface.domain.center, dtype=float)

    def snap(y: float, z: float) -> tuple[float, float]:
        if math.hypot(y - c[0], z - c[1]) < 1e-12:
            return float(y), float(z)  # no ray through the centre itself
        p = rim_points(surface, [math.atan2(z - c[1], y - c[0])])[0]
        return float(p[0]), float(p[1])

    return snap


def _as_surface(spec_or_surface: Any):
    if isinstance(spec_or_surface, str | dict):
        return resolve(spec_or_surface)
    return spec_or_surface


# ---------------------------------------------------------------------------
# documents


def _design(doc: Any):
    """The strategy design inside a document (the document itself for a bare design)."""
    return getattr(doc, "design", doc)


def _replace_design(doc: Any, design: Any) -> Any:
    if doc is _design(doc):
        return design
    return dataclasses.replace(doc, design=design)


def _design_error():
    from studio.design.errors import DesignError

    return DesignError


def _strategy(design: Any):
    from studio.design.strategy import strategy_of

    return strategy_of(design)


def strategy_name(doc: Any) -> str:
    """The name of the document's strategy ("central", "caged")."""
    return str(getattr(_design(doc), "strategy", ""))


def _strategy_for(surface_spec_value: Any, n_ribbons: int = 8) -> str:
    """The strategy the studio designs a surface with: a preset's own (when it
    is built; else central, whose build then says why it cannot), a typed
    surface of revolution central, a typed open surface (part of its rim in
    the air) sliced, any other typed surface caged."""
    from studio.design.strategy import strategies

    if isinstance(surface_spec_value, str):
        name = preset_strategy(surface_spec_value)
        return name if name in strategies() else "central"
    from studio.design.surfaces import symmetry_problem

    try:
        central = symmetry_problem(_as_surface(surface_spec_value), int(n_ribbons)) is None
    except Exception:  # a surface whose rim or lift cannot be evaluated: its build says so
        central = True
    if central:
        return "central"
    from studio.design.sliced import is_open

    try:
        return "sliced" if is_open(_as_surface(surface_spec_value)) else "caged"
    except Exception:  # as above: the caged build then says why
        return "caged"


def new_document(surface_spec_value: Any) -> Any:
    """The default document on a surface (preset name or spec), of the strategy
    that designs it (see _strategy_for)."""
    from studio.design.document import DesignDocument
    from studio.design.strategy import strategy_named

    try:
        strategy = strategy_named(_strategy_for(surface_spec_value))
        return DesignDocument(design=strategy.default_design(surface_spec_value))
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc


def preset_document(name: str) -> Any:
    return new_document(name)


def surface_key(doc: Any) -> str:
    """A value that changes exactly when the document's surface changes."""
    return "" if doc is None else _spec_key(_design(doc).surface)


def surface_of(doc: Any):
    return resolve(_design(doc).surface)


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
        with _cache_lock:  # the typed surface is already compiled: keep it
            _surface_cache[_spec_key(spec)] = surface
    design = _design(doc)
    from studio.design.strategy import strategy_named

    try:
        name = _strategy_for(spec, design.n_ribbons)
        if name == "central" and design.strategy == "central":
            # phi0 and the rest of the central design carry over, as always
            new = dataclasses.replace(design, surface=spec, points=None, widths=None)
        else:
            fresh = strategy_named(name).default_design(spec)
            # fields only: a sliced design's n_ribbons is a property (slices + 1)
            fields = {f.name for f in dataclasses.fields(fresh)}
            new = dataclasses.replace(fresh, **{k: getattr(design, k) for k in _KEPT_SETTINGS
                                                if k in fields and hasattr(design, k)})
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return _replace_design(doc, new)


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
_POINTS_MEMO_SIZE = 8


def sample_points(doc: Any) -> SamplePoints:
    """Every handle of the document's strategy, in the strategy's order."""
    with _cache_lock:
        for known, pts in _points_memo:
            if known is doc:  # documents are immutable: the same object, the same handles
                return pts
    pts = _sample_points(doc)
    with _cache_lock:
        _points_memo.append((doc, pts))
        del _points_memo[:-_POINTS_MEMO_SIZE]
    return pts


def _sample_points(doc: Any) -> SamplePoints:
    design = _design(doc)
    surface = surface_of(doc)
    handles = _strategy(design).handles(design, surface)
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
    design = _design(doc)
    surface = surface_of(doc)
    strategy = _strategy(design)
    pts = sample_points(doc)
    if not 0 <= index < len(pts.keys):
        raise DesignProblem(f"the {strategy.name} strategy has no sample point {index}")
    if not pts.movable[index]:
        fixed = ", ".join(n for n, m in zip(pts.names, pts.movable, strict=True) if not m)
        raise DesignProblem(f"{fixed} are fixed in the {strategy.name} strategy")
    try:
        new = strategy.move_handle(design, surface, pts.keys[index], (float(y), float(z)))
    except (_design_error(), ValueError) as exc:
        raise DesignProblem(str(exc)) from exc
    return _replace_design(doc, new)


# ---------------------------------------------------------------------------
# width profiles (issue 12): k control values of w-bar from the joint to the end


def takes_width_profile(doc: Any) -> bool:
    """Whether the document's strategy has a width profile (the central one)."""
    return hasattr(_design(doc), "width_profile")


def width_profile_of(doc: Any) -> tuple[float, ...] | None:
    """The document's width profile (w-bar at the k controls, joint first), or None."""
    return getattr(_design(doc), "width_profile", None)


def min_width_of(doc: Any) -> float | None:
    """The smallest width the laser cuts (mm), None for a strategy without one."""
    v = getattr(_design(doc), "min_width", None)
    return None if v is None else float(v)


def _profile_start(design: Any, k: int) -> np.ndarray:
    """The profile a first edit starts from: the design's own, else its two width
    variables (w1, w2) sampled at the k controls, else uniform (w-bar = 1)."""
    from studio.design.width import normalised_width, profile_positions, profile_width

    u = profile_positions(k)
    if design.width_profile is not None:
        current = np.asarray(design.width_profile, dtype=float)
        if len(current) == k:
            return current
        # another k: the same curve, resampled (Ls = 2, S = 1 + u)
        return np.asarray(profile_width(1.0 + u, 2.0, current), dtype=float)
    if design.widths is not None:
        return np.asarray(normalised_width(1.0 + u, 2.0, design.widths), dtype=float)
    return np.ones(k)


def with_width_profile(doc: Any, values: Any) -> Any:
    """The document with the width profile ``values`` (w-bar, joint first; None:
    uniform). A profile replaces the two width variables (they are exclusive)."""
    design = _design(doc)
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    profile = None if values is None else tuple(float(v) for v in values)
    try:
        new = dataclasses.replace(design, width_profile=profile,
                                  widths=None if profile is not None else design.widths)
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return _replace_design(doc, new)


def with_profile_control(doc: Any, control: int, value: float, k: int) -> Any:
    """The document with width control ``control`` (0: the joint .. k - 1: the
    end) set to w-bar ``value``; a design without a k-point profile starts from
    what its width is now (see _profile_start)."""
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    values = _profile_start(_design(doc), int(k))
    if not 0 <= control < len(values):
        raise DesignProblem(f"width_profile has no control {control} (k = {len(values)})")
    values[control] = float(value)
    return with_width_profile(doc, values)


def with_profile_controls(doc: Any, k: int) -> Any:
    """The document's width profile resampled at ``k`` controls (PCHIP, so the
    curve is the same where it can be); a uniform design stays uniform."""
    design = _design(doc)
    if not takes_width_profile(doc) or design.width_profile is None:
        return doc
    return with_width_profile(doc, _profile_start(design, int(k)))


def cut_widths(ribbons: list[RibbonDraw]) -> tuple[float | None, list[float], float]:
    """(narrowest cut width, each bonded end's width, the narrowest end a wedge
    holds), mm, of assembled ribbons as drawn (None, [] without ribbons); the
    wedge's limit is the design package's (studio.design.profile)."""
    from studio.design.profile import WEDGE_MIN_WIDTH

    widths = [np.asarray(r.width, dtype=float) for r in ribbons if len(r.width)]
    if not widths:
        return None, [], WEDGE_MIN_WIDTH
    ends = [float(w[i]) for w in widths for i in (0, -1)]
    return float(min(w.min() for w in widths)), ends, WEDGE_MIN_WIDTH


def moment_profile_document(doc: Any, k: int) -> Any:
    """The document with the closed-form width profile of k controls
    (studio.design.profile.moment_profile: EI kappa = M0 - P X on its target
    meridian); DesignProblem when the closed form does not hold (a ribbon not
    in one vertical plane) or finds no profile."""
    if not takes_width_profile(doc):
        raise DesignProblem(f"the {strategy_name(doc)} strategy has no width profile")
    from studio.design.profile import moment_profile

    try:
        values = moment_profile(_design(doc), surface_of(doc), int(k))
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return with_width_profile(doc, values)


def settings_of(doc: Any) -> DesignSettings:
    design = _design(doc)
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
    design = _design(doc)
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
        out = _replace_design(doc, new)
        if hasattr(out, "weights"):
            out = dataclasses.replace(out, weights={"w_C": s.w_C, "w_e3": s.w_e3, "w_e1": s.w_e1})
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc
    return out


def document_to_json(doc: Any) -> str:
    return doc.to_json()


def document_from_json(text: str) -> Any:
    from studio.design.document import DesignDocument

    try:
        return DesignDocument.from_json(text)
    except (_design_error(), ValueError, KeyError, TypeError) as exc:
        raise DocumentProblem(str(exc)) from exc


def read_document(path: Path) -> Any:
    """The project file at ``path``, read as the command line reads it: a
    regular file only (a FIFO or /dev/zero would block the window), bounded
    in size and depth, strict UTF-8. DocumentProblem names what is wrong."""
    from studio.design.document import read_project

    try:
        return read_project(path)
    except (_design_error(), ValueError, KeyError, TypeError) as exc:
        raise DocumentProblem(str(exc)) from exc


def documents_equal(a: Any, b: Any) -> bool:
    """Same design (compared through the file format, the thing that matters)."""
    return json.loads(document_to_json(a)) == json.loads(document_to_json(b))


# ---------------------------------------------------------------------------
# drawing a design (runs on the live worker thread: plain data only)


def build(doc: Any):
    """The document's framework (its strategy's build; DesignProblem if invalid)."""
    design = _design(doc)
    try:
        return _strategy(design).build(design, surface_of(doc))
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc


#: samples of one cutting line drawn in the layout
CUT_SAMPLES = 65


def cutting_lines(design: Any, surface: Any = None) -> list[np.ndarray]:
    """Every ribbon's two cutting lines projected on YZ, (CUT_SAMPLES, 2) mm
    each, ribbon by ribbon (the caged strategy's splines through A, B, O, C, D);
    empty for a strategy whose ribbons have no cutting lines of their own."""
    design = _design(design)
    strategy = getattr(design, "strategy", "")
    if strategy not in ("caged", "sliced"):
        return []
    if strategy == "sliced":
        from studio.design.sliced_build import check_layout as sliced_layout

        def check_layout(d, s):
            return sliced_layout(d, s)[:2]
    else:
        from studio.design.caged_build import check_layout

    surface = surface_of(design) if surface is None else surface
    try:
        _, layouts = check_layout(design, surface)
    except Exception:  # a layout that cannot even be interpolated: its build says why
        return []
    out = []
    for lay in layouts:
        u = np.linspace(lay.knots[0], lay.knots[-1], CUT_SAMPLES)
        out += [np.asarray(spl(u), dtype=float) for spl in lay.splines]
    return out


def design_drawing(built: Any) -> dict:
    """Layout and 3D drawings of the target, precursor, cutting lines and wedges
    of a built design (a FrameworkBuild)."""
    design = getattr(built, "design", None)
    cuts = cutting_lines(design) if design is not None else []
    sandwich = design is not None and is_sandwich(design)
    centroid_2d, target_3d, precursor, thin, wedges = [], [], [], [], []
    for r in built.ribbons:
        pts = np.asarray(r.target.points, dtype=float)
        target_3d.append(pts)
        centroid_2d.append(pts[:, 1:3])
        p = r.precursor
        left = np.asarray(p.outline_left, dtype=float)[:, 1:3]
        right = np.asarray(p.outline_right, dtype=float)[:, 1:3]
        precursor.append(np.vstack([left, right[::-1]]))
        if sandwich:
            thin.append(_thin_outline(r))
        for end in r.ends:
            wedges.append(_wedge(r, end))
    return {"centroid_2d": centroid_2d, "target_3d": target_3d, "precursor": precursor,
            "thin_precursor": thin, "wedges": wedges, "cutting_2d": cuts}


def is_sandwich(doc: Any) -> bool:
    """Whether the design narrows its ribbons below eq. 8's width (the two width
    variables or a width profile), so that a thin full-width layer is cut too
    and closes the gaps the narrower ribbons leave (Sec. 2.5.1)."""
    design = _design(doc)
    return (getattr(design, "widths", None) is not None
            or getattr(design, "width_profile", None) is not None)


def _thin_outline(ribbon) -> np.ndarray:
    """The thin layer's flat outline of one ribbon, closed (M, 2) of (y, z) mm:
    the flat centroid +- w/2 along E2 at the full width w of eq. 8, at the nodes
    (the width is piecewise smooth between them)."""
    p = ribbon.precursor
    pts = np.asarray(p.points, dtype=float)[:, 1:3]
    half = 0.5 * np.asarray(ribbon.target.width, dtype=float)[:, None]
    e2 = np.asarray(p.E2, dtype=float)[:, 1:3]
    return np.vstack([pts + half * e2, (pts - half * e2)[::-1]])


def precursor_cut(outlines: list[np.ndarray]) -> list[np.ndarray]:
    """What the laser cuts of one layer: the ribbons' closed outlines (M, 2) mm
    united at the joint, as the export's CUT_THICK/CUT_THIN (studio.export),
    every boundary ring an open (k, 2) array (exteriors first of each part)."""
    import shapely
    from shapely.geometry import Polygon

    from studio.export.outline import contours

    polys = [Polygon(o).buffer(0) for o in outlines if len(o) >= 3]
    if not polys:
        return []
    return contours(shapely.unary_union(polys))


def _wedge(ribbon, end) -> WedgeDraw:
    """A box on the platform under a target end, tilted by the wedge's incline.

    Drawn only: its length runs along the end tangent projected on YZ, its
    height is along X, and it is turned by the end's rotation vector (the
    incline alpha about the axis V) so the designer sees which way each wedge
    tilts.
    """
    t = ribbon.target
    i = 0 if end.name == "L" else -1
    e3 = np.asarray(t.e3[i], dtype=float)
    along = np.array([0.0, e3[1], e3[2]])
    along = along / (np.linalg.norm(along) or 1.0)
    height = np.array([1.0, 0.0, 0.0])
    across = np.cross(height, along)
    axes = np.vstack([along, across, height])
    rot = np.asarray(end.rotation, dtype=float)
    angle = float(np.linalg.norm(rot))
    if angle > 0.0:
        axes = axes @ _rotation_matrix(rot / angle, angle).T
    w = float(t.width[i]) if len(t.width) else 1.0
    size = (0.03 * t.Ls + 0.3, w, 0.012 * t.Ls + 0.2)
    center = np.asarray(end.target_point, dtype=float) - 0.5 * size[2] * axes[2]
    return WedgeDraw(center=center, axes=axes, size=size)


def _rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


# ---------------------------------------------------------------------------
# assembly (the live solve)


def warm_start_key(doc: Any) -> Any:
    """Designs with equal keys can warm-start from each other's solution."""
    d = _design(doc)
    return (surface_key(doc), d.n_ribbons, d.elements, d.central_fraction, d.thickness,
            d.material, d.widths is None)


def simulate(doc: Any, start: Any = None):
    """Assemble the document's design (raises DesignProblem or SimulationError)."""
    from studio.assembly.simulate import SimulationError
    from studio.assembly.simulate import simulate as _simulate

    try:
        return _simulate(doc, surface=surface_of(doc), start=start)
    except SimulationError as exc:
        if getattr(exc, "stage", "") == "design":
            raise DesignProblem(str(exc)) from exc
        raise


def solution_of(sim: Any) -> Any:
    return getattr(sim, "solution", None)


def build_of(sim: Any) -> Any:
    return getattr(sim, "build", None)


def ribbons_to_draw(sim: Any) -> list[RibbonDraw]:
    out = []
    build_ = getattr(sim, "build", None)
    full = None
    if build_ is not None and is_sandwich(sim.design):
        # the thin layer is cut at eq. 8's width of each ribbon's own target
        full = [np.asarray(b.target.width, dtype=float) for b in build_.ribbons]
    for k, r in enumerate(sim.ribbons):
        triads = np.asarray(r.triads, dtype=float)
        out.append(RibbonDraw(points=np.asarray(r.points, dtype=float), e2=triads[:, :, 1],
                              width=np.asarray(r.width, dtype=float),
                              u1=np.asarray(r.u1, dtype=float),
                              width_full=None if full is None else full[k]))
    return out


def errors_of(sim: Any) -> dict[str, float]:
    errors = getattr(sim, "errors", None)
    if errors is None:
        return {}
    if isinstance(errors, dict):
        return {k: float(v) for k, v in errors.items()}
    return {k: float(v) for k, v in errors.to_dict().items()}


def ribbon_errors_of(sim: Any) -> list[dict[str, float]]:
    """Each ribbon's errors (fractions), when the ribbons were solved apart
    (a framework); empty when every ribbon is a copy of one (central)."""
    build_ = getattr(sim, "build", None)
    per = getattr(sim, "ribbon_errors", ()) or ()
    if build_ is None or len(getattr(build_, "solved", ())) <= 1:
        return []
    return [{k: float(v) for k, v in e.to_dict().items()} for e in per]


def max_strain_of(sim: Any) -> float | None:
    v = getattr(sim, "max_strain", None)
    return None if v is None else float(v)


def stable_of(sim: Any) -> bool | None:
    v = getattr(sim, "stable", None)
    return None if v is None else bool(v)


# ---------------------------------------------------------------------------
# optimisation


def build_problem(doc: Any, width_variables: bool):
    """The optimiser's problem for the document being edited (not a file)."""
    from studio.optimize.design_problem import DesignProblem

    return DesignProblem(_as_document(doc), widths=width_variables)


def _as_document(doc: Any) -> Any:
    from studio.design.document import DesignDocument

    return doc if isinstance(doc, DesignDocument) else DesignDocument(design=doc)


def with_best(doc: Any, best_design: dict, best_x: Any) -> Any:
    """The document with the optimiser's best variables ``best_x`` put in, by
    the strategy's own map from variables to a design (sample points, end
    angles, widths). The widths are variables when ``best_x`` has their room."""
    design = _design(doc)
    if best_x is None:
        raise DesignProblem("the optimiser's best design has no variables")
    x = np.asarray(best_x, dtype=float).ravel()
    surface = surface_of(doc)
    strategy = _strategy(design)
    try:
        spaces = [strategy.variables(design, surface, w) for w in (False, True)]
        space = next((sp for sp in spaces if len(sp.names) == len(x)), None)
        named = best_design.get("variables") if isinstance(best_design, dict) else None
        if space is None or (isinstance(named, dict) and tuple(named) != space.names):
            raise DesignProblem(f"the optimiser's {len(x)} variables do not fit this "
                                f"{strategy.name} design (its layout changed since the run)")
        return _replace_design(doc, strategy.design_at(design, surface, space, x))
    except _design_error() as exc:
        raise DesignProblem(str(exc)) from exc


def best_lines(doc: Any, best_design: dict, best_x: Any) -> list[np.ndarray]:
    """Target centroid lines of the best design so far (for the 3D view)."""
    best = with_best(doc, best_design, best_x)
    return [np.asarray(r.target.points, dtype=float) for r in build(best).ribbons]


# ---------------------------------------------------------------------------
# export


def export(doc: Any, folder: Path):
    """Solve the document and write DXF, STL, placement and report into ``folder``.

    Export reads the solve document (design plus assembled shape); if the
    assembly fails the design document alone is exported.
    """
    from studio.assembly.report import solve_document
    from studio.design.output import design_document
    from studio.design.profile import manufacturing
    from studio.export import export_all

    doc = _as_document(doc)
    surface = surface_of(doc)
    try:
        sim = simulate(doc)
        data = solve_document(doc, sim, surface)
        # the report's narrowest width, strain and ends, as `studio solve --json` has them
        data["manufacturing"] = manufacturing(sim.build, sim.max_strain)
    except Exception:  # export the flat design even when the assembly fails
        data = design_document(doc, surface)
    return export_all(data, Path(folder))


# ---------------------------------------------------------------------------
# what the studio can design, in words for the window


#: why a preset of a strategy not built yet cannot be designed (its paper section)
STRATEGY_MISSING = {
    "general": "needs the sliced strategy for open surfaces (Sec. 3): no central point, "
               "not built yet",
}


def preset_strategy(name: str) -> str:
    """The strategy the paper designs preset ``name`` with: central, caged or sliced."""
    from studio.design.strategy import ALIASES
    from studio.geometry.presets import preset_info

    # the paper's class "general" (Sec. 3) is designed by the sliced strategy
    strategy = str(preset_info(name).strategy)
    return ALIASES.get(strategy, strategy)


def preset_problem(name: str) -> str | None:
    """Why the studio cannot design preset ``name`` yet (None: it can)."""
    from studio.design.strategy import strategies

    strategy = preset_strategy(name)
    if strategy == "sliced":
        # the quick refusal of a surface no slice can bond to (eqs. 27, 29);
        # the rest of the sliced layout is checked when it is designed
        from studio.design.sliced import ground_problem

        problem = ground_problem(resolve(name))
        return None if problem is None else f"not designable: {problem}"
    if strategy in strategies():
        return None
    return "not designable yet: " + STRATEGY_MISSING.get(strategy, f"needs the {strategy} "
                                                          "strategy, not built yet")


def design_problem(surface: Any, n_ribbons: int) -> str | None:
    """Why the studio cannot design ``surface`` (a preset name or a Surface)
    with ``n_ribbons`` ribbons; None when it can. A typed surface of
    revolution gets the central strategy, an open one the sliced strategy,
    any other the caged one: the reason is then that layout's first problem
    on it."""
    if isinstance(surface, str):
        return preset_problem(surface)
    try:
        name = _strategy_for(surface, n_ribbons)
        if name == "central":
            from studio.design.surfaces import symmetry_problem

            return symmetry_problem(_as_surface(surface), int(n_ribbons))
        from studio.design.strategy import strategy_named

        strategy = strategy_named(name)
        spec = surface_spec(surface)
        design = strategy.default_design(spec if spec is not None else surface)
        # a sliced design's ribbons are its slices and the connector
        count = ({"n_slices": int(n_ribbons) - 1} if name == "sliced"
                 else {"n_ribbons": int(n_ribbons)})
        design = dataclasses.replace(design, **count)
        problems = strategy.check(design, _as_surface(surface))
    except DesignProblem as exc:
        return str(exc)
    except Exception as exc:  # a surface whose rim or lift cannot be evaluated
        return f"its rim or lift cannot be evaluated ({exc})"
    return f"the {name} strategy: {problems[0]}" if problems else None


def refusal_text(error: str) -> str:
    """A worker's error line without the module path of the studio's own problem
    class ("studio.design.errors.DesignProblem: …" -> "…"): a refusal is one plain
    line; an unexpected exception keeps its type name."""
    import re

    return re.sub(r"^studio(?:\.\w+)+:\s*", "", error.strip())


def flag_summary(flags: list[str]) -> str:
    """'16 steep wedges, 16 overlaps' from export flags (each names its wedges)."""
    counts: dict[str, int] = {}
    for f in flags:
        if "overlap" in f and f.startswith("wedges "):
            kind = "overlap"
        elif "exceeds" in f:
            kind = "steep wedge"
        elif "twist" in f:
            kind = "twisted end"
        elif f.startswith("bonded end "):
            kind = "narrow bonded end"
        elif f.startswith("wedge "):
            kind = "wedge mesh problem"
        else:
            kind = "placement note"
        counts[kind] = counts.get(kind, 0) + 1
    return ", ".join(f"{n} {k}{'s' if n != 1 else ''}" for k, n in counts.items())


def surface_spec_of(doc: Any) -> Any:
    """The document's surface as stored: a preset name or a spec dict."""
    return _design(doc).surface


def preset_spec(name: str) -> dict:
    """The surface spec of preset ``name`` (what the Expression tab can show)."""
    from studio.geometry.presets import preset_info

    return dict(preset_info(name).spec)


def point_inside(doc: Any, y: float, z: float) -> bool:
    """Whether (y, z) mm lies in the document's domain D (closed)."""
    domain = surface_of(doc).domain
    if bool(np.all(domain.contains(y, z))):
        return True
    cy, cz = domain.clamp(y, z)  # on the boundary counts as inside
    return bool(abs(float(cy) - y) + abs(float(cz) - z) < 1e-9)
