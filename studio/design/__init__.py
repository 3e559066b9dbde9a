"""Discretization strategies, target ribbons, the flat precursor and its end
loads, and the design document with its file format. Imports studio.geometry.

Entry points: ``CentralDesign`` (the variables), ``build_central`` /
``build_ribbon0`` (the built ribbons), ``check_design`` / ``repair_points``
(validity for the optimizer), ``DesignDocument`` (the project file) and
``design_document`` (the output of ``studio design --json``).
"""

from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.errors import DesignError
from studio.design.loads import EndLoad
from studio.design.material import Material
from studio.design.output import design_document
from studio.design.precursor import Precursor
from studio.design.ribbons import DesignBuild, Ribbon, build_central, build_ribbon0, check_design
from studio.design.target import TargetRibbon
from studio.design.validity import repair_points

__all__ = [
    "CentralDesign",
    "DesignBuild",
    "DesignDocument",
    "DesignError",
    "EndLoad",
    "Material",
    "Precursor",
    "Ribbon",
    "TargetRibbon",
    "build_central",
    "build_ribbon0",
    "check_design",
    "design_document",
    "repair_points",
]
