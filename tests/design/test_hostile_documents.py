"""Hostile design fields: each is refused in one line naming its path and the
range, before any work is done; every refusal is a StudioInputError."""

from __future__ import annotations

import copy
import json
import math

import pytest

from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.errors import DesignError
from studio.design.limits import ELEMENTS, MAX_POINTS
from studio.design.material import Material
from studio.design.ribbons import build_central, check_design
from studio.design.surfaces import resolve_surface
from studio.geometry import StudioInputError

BASE = {
    "format": "buckle-studio-project",
    "version": 1,
    "surface": "hemisphere",
    "strategy": {"name": "central", "n_ribbons": 8, "points": None, "phi0": 1.5707963267948966,
                 "central_fraction": 0.05, "thickness": "Ls/900", "widths": None},
    "material": {"E": 2500.0, "nu": 0.34},
    "mesh": {"elements": 60},
}
HUGE_INT = 10**400


def _doc(path: str, value):
    data = copy.deepcopy(BASE)
    *parents, key = path.split(".")
    obj = data
    for p in parents:
        obj = obj[p]
    obj[key] = value
    return data


def _refusal(data) -> str:
    with pytest.raises(StudioInputError) as info:
        DesignDocument.from_dict(data)
    assert isinstance(info.value, DesignError)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400
    return msg


OUT_OF_RANGE = [
    ("strategy.thickness", 1e308, "[0.0001, 10] mm"),
    ("strategy.thickness", 1e-9, "[0.0001, 10] mm"),
    ("strategy.thickness", 11.0, "[0.0001, 10] mm"),
    ("strategy.thickness", "Ls/1", "divisor must lie in [20, 100000]"),
    ("strategy.thickness", "Ls/1e9", "divisor must lie in [20, 100000]"),
    ("strategy.thickness", "Ls/0", "thickness must be 'Ls/<number>'"),
    ("strategy.phi0", 1e308, "[-6.28319, 6.28319] rad"),
    ("strategy.phi0", -7.0, "[-6.28319, 6.28319] rad"),
    ("strategy.phi0", 1e16, "[-6.28319, 6.28319] rad"),
    ("material.E", 1e308, "[0.001, 1e+07] MPa"),
    ("material.E", 1e-9, "[0.001, 1e+07] MPa"),
    ("material.E", 0.0, "must be positive"),
    ("material.nu", 0.5, "(-1, 0.5)"),
    ("material.nu", -1.0, "(-1, 0.5)"),
    ("material.nu", 10.0, "(-1, 0.5)"),
    ("material.elastic_strain", 0.0, "[0.0001, 1]"),
    ("material.elastic_strain", 3.0, "[0.0001, 1]"),
    ("strategy.n_ribbons", 0, "1..64"),
    ("strategy.n_ribbons", 65, "1..64"),
    ("strategy.n_ribbons", 10**9, "1..64"),
    ("strategy.central_fraction", 0.5, "[0, 0.5)"),
    ("strategy.central_fraction", -0.1, "[0, 0.5)"),
    ("mesh.elements", ELEMENTS[1] + 1, f"{ELEMENTS[0]}..{ELEMENTS[1]}"),
    ("mesh.elements", 2000, f"{ELEMENTS[0]}..{ELEMENTS[1]}"),
    ("mesh.elements", 3, f"{ELEMENTS[0]}..{ELEMENTS[1]}"),
    ("strategy.widths", [0.0, 0.5], "[0.05, 1]"),
    ("strategy.widths", [0.5, 2.0], "[0.05, 1]"),
]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("path, value, words", OUT_OF_RANGE)
def test_out_of_range_field_names_its_path_and_range(path, value, words):
    msg = _refusal(_doc(path, value))
    assert path in msg, msg
    assert words in msg, msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "path",
    ["material.E", "material.nu", "strategy.phi0", "strategy.central_fraction",
     "strategy.thickness", "material.elastic_strain"],
)
@pytest.mark.parametrize("value", [HUGE_INT, -HUGE_INT, math.inf, -math.inf, math.nan])
def test_non_finite_or_huge_numbers_are_refused_by_path(path, value):
    msg = _refusal(_doc(path, value))
    assert path in msg and "finite" in msg, msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("path", ["strategy.n_ribbons", "mesh.elements"])
def test_huge_integers_are_refused_without_printing_them(path):
    msg = _refusal(_doc(path, HUGE_INT))
    assert path in msg and "1329 bits" in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize("count", [MAX_POINTS + 1, 1000, 100_000])
def test_too_many_sample_points_are_refused_before_any_work(count):
    msg = _refusal(_doc("strategy.points", [[0.0, -10.0]] * count))
    assert "strategy.points" in msg and f"at most {MAX_POINTS}" in msg


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "point", [[HUGE_INT, 0.0], [0.0, math.nan], [math.inf, 1.0], [1e308, -1e308]]
)
def test_bad_sample_points_are_refused(point):
    data = _doc("strategy.points", [point])
    with pytest.raises(StudioInputError) as info:
        doc = DesignDocument.from_dict(data)
        problems = check_design(doc.design)
        assert problems and all("\n" not in p for p in problems)
        raise DesignError("; ".join(problems))
    assert "strategy.points" in str(info.value) or "outside D" in str(info.value)


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "weights", [{"w_C": 0.0, "w_e3": 0.0, "w_e1": 0.0}, {"w_C": 0, "w_e3": 0, "w_e1": 0}]
)
def test_all_zero_weights_are_refused(weights):
    assert "must not all be zero" in _refusal(_doc("weights", weights))


@pytest.mark.timeout(20)
@pytest.mark.parametrize(
    "surface, words",
    [
        ({"kind": "implicit", "F": "x - 1"}, "never leaves D"),
        ({"kind": "implicit", "F": "x - 0/0"}, "not a real number"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "region": "y^2 + z^2 <= 0"},
         "D has no area"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "height": 0}, "height must be positive"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 100 + 1/(z + 12.5)"}, "not star-shaped"),
    ],
)
def test_bad_surfaces_are_design_errors_when_the_file_is_read(surface, words):
    msg = _refusal(_doc("surface", surface))
    assert msg.startswith("project file: surface:") and words in msg, msg


def test_slenderness_is_checked_against_the_ribbon_length():
    # a fixed thickness that is in range in mm but thicker than Ls/20 of this ribbon
    design = CentralDesign(surface="hemisphere", thickness=9.0)
    with pytest.raises(DesignError, match=r"9 mm is Ls/8.7.* between Ls/100000 and Ls/20"):
        build_central(design, resolve_surface("hemisphere"))


def test_phi0_is_an_angle_within_two_turns():
    assert CentralDesign(phi0=2 * math.pi).phi0 == 2 * math.pi
    with pytest.raises(DesignError, match=r"phi0 must lie in"):
        CentralDesign(phi0=2 * math.pi + 1e-9)


def test_elastic_strain_round_trips_and_default_files_are_unchanged():
    plain = DesignDocument.from_dict(copy.deepcopy(BASE))
    assert plain.to_dict()["material"] == {"E": 2500.0, "nu": 0.34}
    assert plain.material.elastic_strain == 0.03
    data = _doc("material.elastic_strain", 0.05)
    doc = DesignDocument.from_dict(data)
    assert doc.material == Material(E=2500.0, nu=0.34, elastic_strain=0.05)
    assert DesignDocument.from_json(json.dumps(doc.to_dict())) == doc


SPHERE = "x^2 + y^2 + z^2 - 1"


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "surface, words",
    [
        ({"kind": "implicit", "F": SPHERE, "side": "x < 0"}, "not above the platform"),
        ({"kind": "implicit", "F": SPHERE, "side": "x < 0", "scale": 20}, "not above the platform"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1e-20"}, "must lie in [0.0001, 10] mm"),
        ({"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1e10"}, "must lie in [0.0001, 10] mm"),
        ({"kind": "implicit", "F": SPHERE, "scale": 1e-4}, "must lie in [0.0001, 10] mm"),
    ],
)
def test_degenerate_designs_are_refused_with_the_reason(surface, words):
    design = DesignDocument.from_dict(_doc("surface", surface)).design
    with pytest.raises(DesignError) as info:
        build_central(design)
    assert words in str(info.value) and "\n" not in str(info.value)
    # the optimizer asks check_design first: the same reason, no exception
    problems = check_design(design)
    if "platform" in words:
        assert problems and words in problems[0]


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "F", [SPHERE + " + 1e-3*sin(1e4*(y^2+z^2))", SPHERE + " + 0.1*sin(1e5*x)"]
)
def test_a_surface_that_wiggles_too_fast_is_refused_not_integrated_forever(F):
    design = CentralDesign(surface={"kind": "implicit", "F": F}, elements=40)
    with pytest.raises(DesignError, match="needs more than 5000 integration steps"):
        build_central(design)


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "F", ["x*exp(y^2+z^2) - 1", "(x^2 + y^2 + z^2 - 1)*cosh(1000*x)", "x - 1 + 1e-6*log(y^2+z^2)"]
)
def test_overflowing_gradients_build_or_are_refused_never_warn_or_leak(F):
    # pytest turns numpy RuntimeWarnings into errors: none may escape, and no
    # scipy ValueError either (a NaN normal used to reach solve_ivp)
    design = CentralDesign(surface={"kind": "implicit", "F": F}, elements=20)
    try:
        problems = check_design(design)
        if not problems:
            build_central(design)
    except StudioInputError as exc:
        problems = [str(exc)]
    assert all("\n" not in p for p in problems)


def test_a_normal_that_is_not_finite_at_the_centre_is_named():
    design = CentralDesign(
        surface={"kind": "implicit", "F": "(x^2 + y^2 + z^2 - 1)*cosh(1000*x)"}, elements=20
    )
    with pytest.raises(DesignError, match=r"no normal over the centre point \(0, 0\) mm"):
        build_central(design)


def _parametric(x: str) -> dict:
    return {"kind": "parametric", "x": x, "y": "alpha*cos(beta)", "z": "alpha*sin(beta)",
            "alpha_range": [0, 1], "beta_range": [0, "2*pi"]}


@pytest.mark.timeout(30)
@pytest.mark.parametrize("x", ["sqrt(1 - alpha^2)", "sin(1e6*alpha)"])
def test_a_surface_too_costly_to_follow_is_refused_by_a_work_budget(x):
    # the parametric hemisphere took 57 s (445,874 evaluations) before the budget
    design = CentralDesign(surface=_parametric(x), elements=20)
    with pytest.raises(DesignError, match="needs more than 50000 evaluations of the surface"):
        build_central(design)


def test_the_work_budget_leaves_healthy_parametric_surfaces_alone():
    build = build_central(CentralDesign(surface=_parametric("1 - alpha^2"), elements=20))
    assert len(build.ribbons) == 8


@pytest.mark.parametrize("n, elements", [(64, 480), (11, 480), (64, 76)])
def test_the_product_of_ribbons_and_elements_is_bounded(n, elements):
    data = _doc("strategy.n_ribbons", n)
    data["mesh"]["elements"] = elements
    msg = _refusal(data)
    assert "n_ribbons x elements must be at most 4800" in msg and str(n * elements) in msg


@pytest.mark.parametrize("n, elements", [(8, 480), (10, 480), (64, 75)])
def test_designs_up_to_the_product_are_taken(n, elements):
    assert CentralDesign(n_ribbons=n, elements=elements).elements == elements


LONG = "a" * 100_000


@pytest.mark.timeout(10)
@pytest.mark.parametrize(
    "path, value",
    [
        ("surface", LONG),
        ("strategy.release", LONG),
        ("strategy.name", LONG),
        ("strategy.thickness", LONG),
        ("strategy.points", [[LONG, 0.0]]),
        ("material.E", LONG),
        ("strategy.widths", [LONG]),
        ("surface", {"kind": "implicit", "F": "x - 0/0 + " + "+".join(["y"] * 990)}),
        ("surface", {"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "side": LONG}),
        ("surface", {"kind": "implicit", "F": "x^2 + y^2 + z^2 - 1", "scale": LONG}),
    ],
)
def test_long_user_values_are_quoted_short(path, value):
    msg = _refusal(_doc(path, value))
    assert len(msg) < 400 and "a" * 100 not in msg, msg


@pytest.mark.parametrize(
    "points, words",
    [
        (((0.0, -1e-300),), "sample point A coincides with O"),
        (((0.0, 0.0),), "sample point A coincides with O"),
        (((0.0, -10.0), (0.0, -10.0)), "sample point A1 coincides with A2"),
        (((0.0, -25.0 + 1e-12),), "sample point A coincides with L"),
    ],
)
def test_coinciding_points_are_named(points, words):
    (problem,) = check_design(CentralDesign(points=points))
    assert problem.startswith(words) and "L, A" in problem


@pytest.mark.parametrize(
    "section, key",
    [("material", "elastic_strian"), ("strategy", "thicknes"), ("mesh", "element"),
     ("strategy", "__class__")],
)
def test_a_misspelt_key_is_refused_not_ignored(section, key):
    data = copy.deepcopy(BASE)
    data[section][key] = 0.05
    msg = _refusal(data)
    assert f"{section} has unknown key(s) '{key}'" in msg
