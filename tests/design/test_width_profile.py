"""Width profiles (issue 12): the data model, the closed form EI kappa = M0 - P X
and what it builds, the refusals and the manufacturing report."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from studio.assembly.simulate import simulate
from studio.cli import main
from studio.design.central import CentralDesign, thickness_of
from studio.design.document import DesignDocument
from studio.design.errors import DesignError
from studio.design.profile import manufacturing, moment_fit, moment_profile
from studio.design.ribbons import build_central
from studio.design.surfaces import resolve_surface
from studio.design.width import profile_width


@pytest.fixture(scope="module")
def hemisphere():
    return resolve_surface("hemisphere")


@pytest.fixture(scope="module")
def sinusoid():
    return resolve_surface("sinusoid")


def test_profile_width_is_a_symmetric_pchip_through_the_controls():
    Ls = 80.0
    controls = (1.0, 0.3, 0.6, 0.9)
    u = np.linspace(0.0, 1.0, 4)
    # the controls sit at |S - Ls/2| / (Ls/2) = j / (k - 1), on both halves
    assert profile_width(0.5 * Ls + 0.5 * Ls * u, Ls, controls) == pytest.approx(controls)
    assert profile_width(0.5 * Ls - 0.5 * Ls * u, Ls, controls) == pytest.approx(controls)
    S = np.linspace(0.0, Ls, 401)
    w = profile_width(S, Ls, controls)
    assert w == pytest.approx(w[::-1])
    # shape preserving: never below the smallest nor above the largest control
    assert w.min() >= 0.3 - 1e-12 and w.max() <= 1.0 + 1e-12


def test_the_cut_width_is_eq8_times_the_profile_clipped_at_min_width(hemisphere):
    d = CentralDesign(surface="hemisphere", width_profile=(1.0, 0.05, 0.5), min_width=0.8)
    plain = build_central(CentralDesign(surface="hemisphere"), hemisphere).ribbons[0]
    cut = build_central(d, hemisphere).ribbons[0]
    S, full = plain.target.S, plain.precursor.width
    expected = np.maximum(full * profile_width(S, plain.Ls, d.width_profile), 0.8)
    assert cut.precursor.width == pytest.approx(expected)
    assert cut.precursor.width.min() == pytest.approx(0.8)
    assert np.all(cut.precursor.width <= full + 1e-12)


def test_project_file_round_trip_and_defaults():
    d = CentralDesign(surface="hemisphere", width_profile=(1.0, 0.5, 0.8), min_width=0.7)
    text = DesignDocument(design=d).to_json()
    strategy = json.loads(text)["strategy"]
    assert strategy["width_profile"] == [1.0, 0.5, 0.8] and strategy["min_width"] == 0.7
    assert DesignDocument.from_json(text).design == d
    # files without a profile stay what older studios read
    plain = json.loads(DesignDocument(design=CentralDesign()).to_json())["strategy"]
    assert "width_profile" not in plain and "min_width" not in plain


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"width_profile": (1.0,)}, "width_profile must have 2..16 control values, got 1"),
        ({"width_profile": (1.0,) * 17}, "width_profile must have 2..16 control values, got 17"),
        ({"width_profile": (1.0, 0.0)}, r"width_profile values must lie in \(0, 1\]"),
        ({"width_profile": (1.0, 1.2)}, r"width_profile values must lie in \(0, 1\]"),
        ({"width_profile": (1.0, 1.0), "widths": (1.0, 1.0)},
         "width_profile and widths are exclusive"),
        ({"width_profile": 3}, "width_profile must be a list of numbers"),
        ({"min_width": 0.0}, r"min_width must lie in \[0.001, 10\] mm, got 0"),
        ({"min_width": "thin"}, "min_width must be a number"),
    ],
)
def test_bad_fields_are_refused_by_name(fields, message):
    with pytest.raises(DesignError, match=message):
        CentralDesign(surface="hemisphere", **fields)


@pytest.mark.parametrize(
    ("strategy", "message"),
    [
        ({"width_profile": [1, "x"]}, r"strategy.width_profile\[1\] must be a finite number"),
        ({"width_profile": "moment"}, "strategy.width_profile must be a list"),
        ({"width_profile": [1.0] * 20}, "strategy.width_profile must have 2..16"),
        ({"width_profile": [1, 1], "widths": [1, 1]},
         "strategy.width_profile and widths are exclusive"),
        ({"min_width": 20}, r"strategy.min_width must lie in \[0.001, 10\] mm"),
        ({"min_width": True}, "strategy.min_width must be a finite number"),
    ],
)
def test_bad_project_fields_name_their_path(strategy, message):
    data = json.loads(DesignDocument(design=CentralDesign()).to_json())
    data["strategy"].update(strategy)
    with pytest.raises(DesignError, match=message):
        DesignDocument.from_dict(data)


def test_min_width_above_eq8_width_is_refused(hemisphere):
    d = CentralDesign(surface="hemisphere", width_profile=(1.0, 1.0), min_width=5.0)
    with pytest.raises(DesignError, match=r"min_width 5 mm exceeds the full width of eq. 8 "
                                          r"\(1.536 mm .*lower min_width"):
        build_central(d, hemisphere)


def test_a_uniform_strip_under_pure_end_moments_is_a_circular_arc(hemisphere):
    # w-bar far below the floor: the cut width is min_width everywhere, a uniform
    # strip (1.5 mm, under the joint's 1.536 mm); the closed form with P = 0
    d = CentralDesign(surface="hemisphere", width_profile=(0.01, 0.01), min_width=1.5)
    sim = simulate(d, surface=hemisphere)
    assert sim.build.ribbons[0].precursor.width == pytest.approx(1.5)
    r = np.linalg.norm(sim.ribbons[0].points, axis=1)  # the sphere's centre is O
    assert np.max(np.abs(r - 25.0)) < 0.01  # mm: an arc of radius 25 mm
    assert sim.errors.delta < 5e-4
    # the clamps load it by pure moments M = EI / R, no thrust
    t = thickness_of(d.thickness, sim.build.ribbons[0].Ls)
    EI = 2500.0 * 1.5 * t**3 / 12.0
    for reaction in sim.solution.reactions:
        M = np.linalg.norm(reaction[3:])
        assert M == pytest.approx(EI / 25.0, rel=0.01)
        assert np.linalg.norm(reaction[:3]) * 25.0 < 1e-3 * M


def test_the_closed_form_on_the_hemisphere_beats_eq8(hemisphere):
    d = CentralDesign(surface="hemisphere")
    fit = moment_fit(d, hemisphere)
    # a constant curvature is bent exactly: no bound binds (score 0)
    assert fit.score == pytest.approx(0.0, abs=1e-9)
    assert np.all(fit.wbar <= 1.0 + 1e-12) and np.all(fit.width >= d.min_width)
    profile = moment_profile(d, hemisphere, 8)
    plain = simulate(d, surface=hemisphere).errors.delta
    profiled = simulate(dataclasses.replace(d, width_profile=profile), surface=hemisphere)
    assert plain == pytest.approx(0.03532, abs=1e-5)
    assert profiled.errors.delta < 0.002 < plain  # 0.117 % against 3.532 %


@pytest.mark.parametrize("elements", [60, 120])
def test_a_profiled_strip_reproduces_the_raised_cosine_meridian(sinusoid, elements):
    # x = 12.5 (1 + cos(pi rho / 25)) mm: the sinusoid preset's meridian
    d = CentralDesign(surface="sinusoid", elements=elements)
    profile = moment_profile(d, sinusoid, 8)
    sim = simulate(dataclasses.replace(d, width_profile=profile), surface=sinusoid)
    p = sim.ribbons[0].points
    x = 12.5 * (1.0 + np.cos(np.pi * np.hypot(p[:, 1], p[:, 2]) / 25.0))
    # stated tolerance: 0.1 mm (0.4 % of the 25 mm height) and delta-bar 0.3 %;
    # measured 0.053 / 0.023 mm and 0.204 / 0.161 % at 60 / 120 elements, and the
    # straight ribbon of eq. 8's width is at 19.6 %
    assert np.max(np.abs(p[:, 0] - x)) < 0.1
    assert sim.errors.delta < 0.003


def test_the_closed_form_needs_a_planar_ribbon(hemisphere):
    d = CentralDesign(surface="hemisphere", points=((3.0, -10.0),))
    with pytest.raises(DesignError, match="needs a planar ribbon"):
        moment_profile(d, hemisphere)
    with pytest.raises(DesignError, match="control count must be an integer in 2..16"):
        moment_profile(CentralDesign(surface="hemisphere"), hemisphere, 1)


def test_manufacturing_report(hemisphere):
    d = CentralDesign(surface="hemisphere", width_profile=(0.01, 0.01), min_width=0.6)
    sim = simulate(d, surface=hemisphere)
    m = manufacturing(sim.build, sim.max_strain)
    assert m["min_width"] == pytest.approx(0.6) and m["min_width_setting"] == 0.6
    assert m["max_strain"] == pytest.approx(sim.max_strain)
    # the ends are 0.6 mm wide: less than a wedge's 1 mm bonding face
    assert [(e["name"], e["wide_enough"]) for e in m["ends"]] == [("L", False), ("R", False)]
    wide = manufacturing(build_central(CentralDesign(surface="hemisphere"), hemisphere))
    assert all(e["wide_enough"] for e in wide["ends"]) and wide["min_width_setting"] is None


def test_cli_width_profile_moment(tmp_path, capsys):
    out = tmp_path / "solve.json"
    assert main(["solve", "hemisphere", "--width-profile", "moment", "--profile-controls", "4",
                 "--elements", "30", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["strategy"]["width_profile"]) == 4
    assert doc["manufacturing"]["min_width"] >= 0.5
    assert doc["manufacturing"]["max_strain"] == pytest.approx(doc["strain"]["max"])
    assert main(["solve", "hemisphere", "--width-profile", "1,0.5", "--elements", "20"]) == 0
    text = capsys.readouterr().out
    assert "narrowest cut width" in text and "bonded ends: all 2 wide enough" in text
    assert main(["solve", "hemisphere", "--width-profile", "0.01,0.01", "--min-width", "0.6",
                 "--elements", "20"]) == 0
    text = capsys.readouterr().out
    assert text.count("TOO NARROW for its wedge") == 2 and "bonded ends: all" not in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--width-profile", "moment", "--widths", "1,1"], "--width-profile and --widths are "
         "exclusive"),
        (["--width-profile", "1,two"], "--width-profile must be 'moment' or numbers"),
        (["--profile-controls", "4"], "--profile-controls sets the control count"),
        (["--width-profile", "moment", "--point", "3,-10"], "needs a planar ribbon"),
        (["--width-profile", "1,1", "--min-width", "5"], "min_width 5 mm exceeds"),
    ],
)
def test_cli_refusals_are_one_line(argv, message, capsys):
    assert main(["design", "hemisphere", "--elements", "20", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_an_inflection_fixes_the_ratio_of_end_moment_to_thrust(sinusoid):
    # the raised cosine turns from concave to convex at half its height: EI > 0
    # needs M = M0 - P X to vanish there, so M0 = P H / 2
    fit = moment_fit(CentralDesign(surface="sinusoid"), sinusoid)
    assert fit.m0 / fit.p == pytest.approx(0.5, abs=2e-3)
    assert np.all(fit.width > 0.0) and fit.score < 1e-9
    # and the curvature's sign is the moment's all along (EI > 0)
    M = fit.m0 - fit.p * fit.X / fit.X.max()
    bent = np.abs(fit.kappa) > 1e-3 * np.abs(fit.kappa).max()
    assert np.all(np.sign(M[bent]) == np.sign(fit.kappa[bent]))
