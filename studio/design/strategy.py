"""The seam between a discretization strategy and everything that uses one.

A strategy says which variables a design has (names, bounds, repair), which
sample points the designer can move and which of them move together
(symmetry partners), and how it builds the target ribbons, their flat
precursors and end loads from a surface, and how the ribbons are joined.
``simulate``, the optimization problem, the CLI and the studio talk only to
this protocol; the central strategy (Sec. 2.1) and the general caged
strategy (Sec. 2.5.2) are its implementations, each in its own module.

The frame model of the whole framework is made by studio.assembly from a
``FrameworkBuild`` (ribbons + joints): the design layer does not import the
mechanics. The central strategy's one-ribbon solve is a shortcut the build
states itself: its ``solved`` ribbons are (0,), the others are rotations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from studio.design.errors import DesignError
from studio.geometry.errors import shown


@dataclass(frozen=True)
class Copy:
    """Ribbon ``index`` of a build is solved ribbon ``source`` turned by
    ``angle`` (rad) about the X axis through O (0 for a ribbon solved itself)."""

    source: int
    angle: float = 0.0


@dataclass(frozen=True)
class Joint:
    """A rigid joint: the nodes (ribbon index, node index) it merges into one."""

    name: str
    members: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class FrameworkBuild:
    """A built design: every ribbon (target, precursor, end loads), the joints
    that tie the solved ones together, and how the others follow from them.

    ``solved`` lists the ribbons the frame model holds; ``copies[k]`` says how
    ribbon k follows (itself, or a rotation of a solved ribbon).
    """

    design: object
    ribbons: tuple  # of studio.design.ribbons.Ribbon
    center: np.ndarray  # (2,) O, mm
    solved: tuple[int, ...]
    copies: tuple[Copy, ...]
    joints: tuple[Joint, ...] = ()
    beta: float = 0.0  # in-plane orientation of the precursor about O, rad


@dataclass(frozen=True)
class Handle:
    """A sample point the designer can move, in the YZ plane (mm).

    ``kind`` "end" slides along the boundary of D (only its ray angle is
    free), "inner" moves freely inside D. ``partners`` are the names of the
    handles that move with it by symmetry; ``ribbon`` the ribbon it shapes
    (-1: several).
    """

    name: str
    position: tuple[float, float]
    kind: str
    ribbon: int
    partners: tuple[str, ...] = ()
    free: bool = True  # False: fixed by the strategy (O) or a symmetry partner


@dataclass(frozen=True)
class VariableSpace:
    """The design variables of one optimization problem: names, box bounds
    (mm, rad for end angles, dimensionless widths) and their current values."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    start: np.ndarray


@runtime_checkable
class Strategy(Protocol):
    """A discretization strategy (see the module docstring)."""

    name: str

    def default_design(self, surface_source) -> object:
        """The default design of this strategy on a preset name or spec."""

    def design_from_dict(self, strategy: dict, common: dict) -> object:
        """A design from a project file's "strategy" object (DesignError naming
        the field); ``common`` holds surface, material and elements."""

    def check(self, design, surface) -> list[str]:
        """Every reason the design cannot be built on ``surface`` (empty if it can)."""

    def build(self, design, surface) -> FrameworkBuild:
        """The framework of ``design`` on ``surface`` (DesignError if invalid)."""

    def handles(self, design, surface) -> list[Handle]:
        """The sample points the designer sees, with their symmetry partners."""

    def move_handle(self, design, surface, name: str, yz) -> object:
        """The design with handle ``name`` moved to ``yz`` (mm) and its partners with it."""

    def variables(self, design, surface, widths: bool) -> VariableSpace:
        """The optimization variables of ``design`` (widths: also the width variables)."""

    def repair(self, design, surface, space: VariableSpace, x: np.ndarray) -> np.ndarray:
        """``x`` clipped to the box and pulled into a buildable region where cheap."""

    def design_at(self, design, surface, space: VariableSpace, x: np.ndarray) -> object:
        """The design whose variables are ``x``."""

    def describe(self, space: VariableSpace, x: np.ndarray) -> dict:
        """The variables ``x`` as JSON data (named as the user knows them)."""


_REGISTRY: dict[str, Strategy] = {}


def register(strategy: Strategy) -> Strategy:
    """Make a strategy known by its name (project files name it)."""
    _REGISTRY[strategy.name] = strategy
    return strategy


#: the presets' class names (studio.geometry.presets) that name a strategy:
#: the paper's "general" surfaces (Sec. 3) are designed by slices
ALIASES = {"general": "sliced"}


def strategy_named(name: str) -> Strategy:
    """The strategy of this name (DesignError listing the known ones)."""
    _load_builtin()
    try:
        return _REGISTRY[ALIASES.get(name, name)]
    except KeyError:
        raise DesignError(
            f"strategy {shown(name)} is not known (known: {', '.join(sorted(_REGISTRY))})"
        ) from None


def strategy_of(design) -> Strategy:
    """The strategy that made ``design`` (its class names it)."""
    return strategy_named(getattr(design, "strategy", ""))


def strategies() -> tuple[str, ...]:
    """Names of the known strategies."""
    _load_builtin()
    return tuple(sorted(_REGISTRY))


def _load_builtin() -> None:
    # the built-in strategies register on import; imported here (not at the top)
    # because they import this module for its dataclasses (a module imported
    # once costs nothing the second time)
    from studio.design import caged_strategy, central_strategy, sliced_strategy  # noqa: F401
