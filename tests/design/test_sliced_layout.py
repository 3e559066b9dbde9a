"""The sliced strategy (Sec. 3, Fig. 5(a)): slice geometry, the connector and
its joints, symmetry, the project file and the refusals."""

import math

import numpy as np
import pytest

from studio.design.caged_build import _psi_at_joint
from studio.design.document import DesignDocument
from studio.design.errors import DesignError
from studio.design.sliced import SlicedDesign, cuts_of, lift_near, orbits
from studio.design.sliced_build import build_sliced
from studio.design.strategy import strategy_named, strategy_of
from studio.design.surfaces import resolve_surface

#: a saddle typed by hand (no preset): it arches along Z, onto the plane at
#: z = +-20 mm, and rises along Y towards its free edges y = +-15 mm
SADDLE = {"kind": "explicit", "f": "0.6*(1 - z^2)*(1 + 0.3*y^2)",
          "y_range": [-0.75, 0.75], "z_range": [-1, 1], "scale": 20.0}


@pytest.fixture(scope="module")
def arch():
    surface = resolve_surface("arch")
    design = strategy_named("sliced").default_design("arch")
    return design, surface, build_sliced(design, surface)


def test_presets_of_the_general_class_are_designed_by_slices():
    assert strategy_named("general") is strategy_named("sliced")
    assert strategy_named("sliced").default_design("arch").n_slices == 7
    assert strategy_named("sliced").default_design("general-29").n_slices == 4


def test_slices_end_on_the_plane_and_the_connector_does_not(arch):
    design, surface, build = arch
    n = design.n_slices
    assert len(build.ribbons) == n + 1 and build.solved == tuple(range(n + 1))
    size = 48.0  # the arch's D is 32 x 48 mm
    for rib in build.ribbons[:n]:
        x_ends = rib.target.points[[0, -1], 0]
        assert np.all(np.abs(x_ends) < 1e-3 * size)
        assert [e.name for e in rib.ends] == ["L", "R"]
        assert rib.target.points[rib.target.n_elements // 2, 0] > 0.2 * size  # it rises
    # every cutting line's ends on the boundary, where the surface meets x = 0
    cuts = cuts_of(design, surface)
    tips = cuts[:, :, [0, 4]].reshape(-1, 2)
    assert np.all(np.abs(lift_near(surface, tips)) < 1e-3 * size)
    conn = build.ribbons[n]
    assert conn.ends == ()  # joined to the outer slices, in the air
    assert conn.target.points[0, 0] > 0.2 * size and conn.target.points[-1, 0] > 0.2 * size


def test_the_slices_run_along_z_and_are_parallel(arch):
    design, surface, build = arch
    for rib in build.ribbons[:design.n_slices]:
        y = rib.target.points[:, 1]
        assert np.ptp(y) < 1e-6  # the straight default: the slice y = const
    ys = [rib.target.points[0, 1] for rib in build.ribbons[:design.n_slices]]
    assert np.allclose(np.diff(ys), np.diff(ys)[0])  # equal strips


def test_the_connector_runs_through_every_slice_middle_and_shares_its_node(arch):
    design, surface, build = arch
    n = design.n_slices
    cuts = cuts_of(design, surface)
    assert len(build.joints) == n
    for k, joint in enumerate(build.joints):
        (s, i), (c, j) = joint.members
        assert (s, c) == (k, n)
        slice_, conn = build.ribbons[s], build.ribbons[c]
        # the middle is the mean of the two lines' M, and the connector passes there
        mid = cuts[k, :, 2].mean(axis=0)
        assert np.allclose(slice_.target.points[i, 1:], mid, atol=1e-9)
        assert np.allclose(conn.target.points[j], slice_.target.points[i], atol=1e-5)
        # one node in the flat precursor, too
        assert np.array_equal(conn.precursor.points[j], slice_.precursor.points[i])
    assert build.joints[0].members[1][1] == 0  # the connector ends at slices 1 and n
    assert build.joints[-1].members[1][1] == build.ribbons[n].target.n_elements


def test_the_rigid_joints_keep_the_target_angles_in_the_flat_precursor(arch):
    design, _, build = arch
    n = design.n_slices
    conn = build.ribbons[n]
    for joint in build.joints:
        (s, i), (_, j) = joint.members
        rib = build.ribbons[s]
        target = _psi_at_joint(rib.target, i) - _psi_at_joint(conn.target, j)
        E3s, E3c = rib.precursor.E3[i], conn.precursor.E3[j]
        flat = math.atan2(E3s[2], E3s[1]) - math.atan2(E3c[2], E3c[1])
        assert math.remainder(flat - target, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_mirrors_reduce_the_seventy_sample_points(arch):
    design, surface, _ = arch
    obs = orbits(design, surface)
    assert sum(len(o.members) for o in obs) == 70  # 7 slices x 2 lines x 5 points
    space = strategy_of(design).variables(design, surface, widths=True)
    # per pair of mirror slices 8, the middle slice 4: 28; widths: 4 slice orbits + connector
    assert len(space.names) == 28 + 2 * 5
    unsym = SlicedDesign(surface="arch", symmetry=())
    assert len(strategy_of(unsym).variables(unsym, surface, widths=False).names) == 7 * 2 * 8


def test_variables_round_trip_and_partners_move_mirrored(arch):
    design, surface, _ = arch
    st = strategy_of(design)
    space = st.variables(design, surface, widths=False)
    again = st.design_at(design, surface, space, space.start)
    assert np.allclose(cuts_of(again, surface), cuts_of(design, surface), atol=1e-9)
    moved = st.move_handle(design, surface, "S1.B1", (12.0, -10.0))
    c = cuts_of(moved, surface)
    b = c[0, 0, 1]
    assert b[1] == pytest.approx(-10.0, abs=1e-9)
    # its images: along Z (C1 of slice 1) and across (B2 of slice 7, and C2)
    assert np.allclose(c[0, 0, 3], [b[0], -b[1]], atol=1e-9)
    assert np.allclose(c[6, 1, 1], [-b[0], b[1]], atol=1e-9)
    assert np.allclose(c[6, 1, 3], [-b[0], -b[1]], atol=1e-9)
    names = {h.name: h for h in st.handles(moved, surface)}
    assert set(names["S1.B1"].partners) == {"S1.C1", "S7.B2", "S7.C2"}
    assert names["S1.A1"].kind == "end" and names["S4.M1"].kind == "inner"


def test_the_project_file_keeps_a_sliced_design(arch):
    design, surface, _ = arch
    moved = strategy_of(design).move_handle(design, surface, "S2.M1", (9.0, 1.0))
    moved = SlicedDesign(**{**moved.__dict__, "widths": ((0.8, 0.9),) * 8,
                            "connector_width": 3.0})
    doc = DesignDocument(design=moved)
    back = DesignDocument.from_json(doc.to_json())
    assert back.design == moved
    assert doc.to_dict()["strategy"]["name"] == "sliced"


def test_slices_that_cannot_reach_the_plane_are_refused_saying_where():
    # slices along Y would end on the saddle's free edges y = +-15 mm, in the air
    surface = resolve_surface(SADDLE)
    along_y = SlicedDesign(surface=SADDLE, direction=0.0, n_slices=5, elements=24)
    problems = strategy_of(along_y).check(along_y, surface)
    assert len(problems) == 1
    msg = problems[0]
    assert "along Y" in msg and "x = 0" in msg and "(y, z) = (" in msg and "\n" not in msg
    with pytest.raises(DesignError, match="along Y"):
        build_sliced(along_y, surface)
    # eq. 27 as printed (its preset without the plane it stands on) never reaches the platform
    printed = {k: v for k, v in resolve_surface("general-27").spec().items() if k != "plane"}
    d27 = SlicedDesign(surface=printed)
    with pytest.raises(DesignError, match=r"never meets the assembly plane x = 0 .* mm above"):
        build_sliced(d27)
    # eq. 29's cone band touches the platform only along its seam: no chord
    # rises between two ends on it (its rings do: tests/design/test_sliced_rings.py)
    d29 = SlicedDesign(surface="general-29", n_slices=4, family="chords")
    with pytest.raises(DesignError, match=r"only along the line from \(-24.*no chord can rise.*"
                                          r"family 'lines'"):
        build_sliced(d29)


def test_an_end_moved_onto_a_free_edge_is_refused_naming_the_slice():
    surface = resolve_surface(SADDLE)
    design = SlicedDesign(surface=SADDLE, n_slices=5, elements=24)
    cuts = np.array(cuts_of(design, surface))
    cuts[0, 0, 0] = [-15.0, -10.0]  # A1 of slice 1 onto the edge y = -15, in the air
    problems = strategy_of(design).check(SlicedDesign(**{**design.__dict__,
                                                          "cuts": cuts}), surface)
    assert any(p.startswith("slice 1:") and "above the assembly plane" in p for p in problems)


def test_crossing_cutting_lines_are_refused_naming_the_slices():
    surface = resolve_surface(SADDLE)
    design = SlicedDesign(surface=SADDLE, n_slices=5, elements=24)
    st = strategy_of(design)
    cuts = cuts_of(design, surface)
    other = cuts[1, 1, 1]  # B2 of slice 2
    bad = st.move_handle(design, surface, "S1.B1", (other[0] - 1.0, other[1]))
    problems = st.check(bad, surface)
    assert len(problems) == 1
    assert problems[0].startswith("slice 1: cutting line 1 crosses cutting line 2 of slice 2")
    with pytest.raises(DesignError, match="slice 1"):
        build_sliced(bad, surface)


def test_a_point_outside_d_and_a_folding_connector_are_refused_naming_the_ribbon():
    surface = resolve_surface(SADDLE)
    design = SlicedDesign(surface=SADDLE, n_slices=5, elements=24, symmetry=())
    st = strategy_of(design)
    with pytest.raises(DesignError, match=r"S1.B1 at \(16, -10\) mm lies off every chord"):
        st.move_handle(design, surface, "S1.B1", (16.0, -10.0))  # beyond the edge y = 15 mm
    y = float(cuts_of(design, surface)[0, 0, 1, 0])
    out = st.move_handle(design, surface, "S1.B1", (y, -25.0))  # beyond the rim z = -20 mm
    problems = st.check(out, surface)
    assert problems and problems[0].startswith(f"slice 1: sample point B1 ({y:.4g}, -25) lies "
                                               "outside D")
    # middles that zigzag along the slices fold the connector's flat outline
    cuts = np.array(cuts_of(design, surface))
    for k in range(5):
        cuts[k, :, 2, 1] = 6.0 if k % 2 else -6.0
    zigzag = SlicedDesign(**{**design.__dict__, "cuts": cuts})
    with pytest.raises(DesignError, match=r"^connector: the flat ribbon's inner edge folds"):
        build_sliced(zigzag, surface)
