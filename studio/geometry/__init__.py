"""Target surfaces: the safe expression compiler, implicit/explicit/parametric
surfaces and surfaces of revolution, their projection domain D on the YZ plane,
and the presets of the paper. Imports numpy and scipy only.

Everything works in mm (physical = scale * equation coordinates). Start with
``load_preset('hemisphere')`` or ``surface_from_spec({...})``.
"""

from studio.geometry.errors import StudioInputError
from studio.geometry.explicit import ExplicitSurface
from studio.geometry.expr import Expression, ExpressionError, compile_expression
from studio.geometry.implicit import ImplicitSurface
from studio.geometry.parametric import ParametricSurface
from studio.geometry.presets import (
    PaperError,
    PresetError,
    PresetInfo,
    list_presets,
    load_preset,
    preset_info,
    preset_names,
)
from studio.geometry.revolution import RevolutionSurface
from studio.geometry.spec import surface_from_spec
from studio.geometry.surface import Domain, Surface, SurfaceError

__all__ = [
    "Domain",
    "Expression",
    "ExpressionError",
    "ExplicitSurface",
    "ImplicitSurface",
    "PaperError",
    "ParametricSurface",
    "PresetError",
    "PresetInfo",
    "RevolutionSurface",
    "StudioInputError",
    "Surface",
    "SurfaceError",
    "compile_expression",
    "list_presets",
    "load_preset",
    "preset_info",
    "preset_names",
    "surface_from_spec",
]
