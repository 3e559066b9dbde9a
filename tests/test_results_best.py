"""Every published optimum re-solves to the figure docs/results.md reports
(one `studio solve results/best/NAME.project.json` per row)."""

from pathlib import Path

import pytest

from studio.assembly.simulate import simulate
from studio.design.document import read_project

BEST = Path(__file__).resolve().parents[1] / "results" / "best"

#: delta-bar (%) as docs/results.md reports it, to its three decimals
PUBLISHED = {
    "hemisphere": 3.532,
    "paraboloid": 2.169,
    "sinusoid": 13.009,
    "drum": 4.020,
    "drum-fixed-width": 10.827,
    # the general caged surfaces (8-ribbon frameworks)
    "ellipsoid": 0.722,
    "ellipsoid-fixed-width": 0.762,
    "ellipsoid-printed": 1.233,
    "caged-23": 6.414,
    "caged-24": 6.295,
    "caged-24-full-frame": 2.160,  # the full-frame wedge reading (docs/results.md)
    "general-26": 5.1259,  # 7 slices + connector, widths (AGA 50 x 26, cancelled at 1 h 12 min)
    "general-27": 4.8642,  # on its plane x = 0.5, 7 slices + connector, widths (AGA 50 x 36)
    # the sliced open surfaces (issue 13: 7 slices and a connector)
    "arch": 8.502,  # the AGA's first 50 of 100 generations (docs/results.md)
    "general-28": 18.800,  # the best of CMA-ES's first population only (docs/results.md)
    # width profiles (issue 12): the closed form, then a short local search
    "hemisphere-profile": 0.103,
    "paraboloid-profile": 0.073,
    "sinusoid-profile": 0.146,
    "drum-profile": 0.709,
    "sinusoid-profile-1mm": 0.836,  # min width 1 mm: its bonded ends fit a wedge
    "general-29": 2.0030,  # 4 rings + connector, ends in their full frames (docs/strategies.md)
}


def test_every_project_file_in_results_best_is_published():
    assert sorted(p.name.removesuffix(".project.json") for p in BEST.glob("*.project.json")) \
        == sorted(PUBLISHED)


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_a_published_optimum_re_solves_to_its_figure(name):
    doc = read_project(BEST / f"{name}.project.json")
    assert 100 * simulate(doc).errors.delta == pytest.approx(PUBLISHED[name], abs=6e-4)
