"""Every refusal of the core belongs to one family the CLI and GUI can catch."""

import pytest

from studio.assembly.simulate import SimulationError
from studio.design.errors import DesignError
from studio.geometry import ExpressionError, PresetError, StudioInputError, SurfaceError
from studio.geometry.spec import surface_from_spec
from studio.mechanics.results import SolverError


@pytest.mark.parametrize(
    "cls", [SurfaceError, ExpressionError, PresetError, DesignError, SimulationError, SolverError]
)
def test_each_core_error_is_a_studio_input_error(cls):
    assert issubclass(cls, StudioInputError)


def test_existing_bases_are_kept_for_old_callers():
    # callers that caught ValueError / RuntimeError keep working
    assert issubclass(SurfaceError, ValueError)
    assert issubclass(DesignError, ValueError)
    assert issubclass(SimulationError, RuntimeError)
    assert issubclass(SolverError, RuntimeError)


def test_a_real_refusal_is_caught_by_the_base():
    with pytest.raises(StudioInputError) as info:
        surface_from_spec({"type": "implicit", "F": "x - __import__('os')"})
    assert "\n" not in str(info.value)
