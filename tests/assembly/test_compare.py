"""Comparing a scan with the assembled design (issue 17 item 2), on scans made
synthetically from solved designs: exact, noisy, partial, with outliers, in
another frame, of another design, and hostile files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from studio.assembly.compare import (
    ScanError,
    check_solve_document,
    compare,
    read_scan,
    ribbon_triangles,
)
from studio.assembly.report import solve_document
from studio.assembly.simulate import simulate
from studio.design.document import load_source
from studio.design.surfaces import resolve_surface

#: stated tolerances of the alignment on a 50 mm part with 0.05 mm noise
ROT_TOL = 3e-3  # rad (0.17 deg)
POINT_TOL = 0.05  # mm, largest displacement of an aligned point from the truth


def _solved(preset: str, elements: int = 24):
    doc = load_source(preset)
    doc = dataclasses.replace(doc, design=dataclasses.replace(doc.design, elements=elements))
    surface = resolve_surface(doc.design.surface)
    return solve_document(doc, simulate(doc, surface=surface), surface), surface


@pytest.fixture(scope="module")
def hemi():
    return _solved("hemisphere")


@pytest.fixture(scope="module")
def parab():
    return _solved("paraboloid")


def _mesh(doc) -> trimesh.Trimesh:
    return trimesh.Trimesh(**trimesh.triangles.to_kwargs(ribbon_triangles(doc)))


def _sample(doc, n=5000, seed=1):
    pts, _ = trimesh.sample.sample_surface(_mesh(doc), n, seed=np.random.default_rng(seed))
    return np.asarray(pts)


def _rotation(axis, angle):
    return trimesh.transformations.rotation_matrix(angle, axis)[:3, :3]


def _offset_check(result, truth, R, t):
    """The alignment undoes x -> R x + t: compare the motion and the points."""
    al = result.alignment
    err = al.rotation @ R
    angle = np.arccos(np.clip((np.trace(err) - 1) / 2, -1, 1))
    assert angle < ROT_TOL
    moved_truth = truth @ R.T + t
    back = moved_truth @ al.rotation.T + al.translation
    assert np.max(np.linalg.norm(back - truth, axis=1)) < POINT_TOL


def test_an_exact_scan_sits_on_the_design_and_gives_the_models_delta_C(hemi):
    doc, surface = hemi
    scan = _sample(doc, 20000)
    res = compare(scan, doc, surface)
    d = res.to_dict()
    assert d["distance_to_design"]["max"] < 1e-6
    assert res.alignment.angle < 1e-6
    assert np.linalg.norm(res.alignment.translation) < 1e-6
    assert d["centroid_coverage"] > 0.97
    # the scan's delta_C estimates the model's from the points alone
    assert d["delta_C"] == pytest.approx(d["delta_C_model"], abs=1e-3)
    # the design is not the target: the scan is off the target surface
    assert 0.1 < d["distance_to_target"]["rms"] < 1.0


def test_a_known_rigid_offset_with_noise_is_recovered(hemi):
    doc, surface = hemi
    truth = _sample(doc, 5000)
    R, t = _rotation([0.3, 1.0, 0.5], 0.4), np.array([3.0, -5.0, 7.0])
    rng = np.random.default_rng(2)
    scan = (truth + rng.normal(0.0, 0.05, truth.shape)) @ R.T + t
    res = compare(scan, doc, surface)
    _offset_check(res, truth, R, t)
    # what is left is the noise: its normal component, sigma = 0.05 mm
    assert 0.04 < res.to_dict()["distance_to_design"]["rms"] < 0.06


def test_a_scan_turned_over_in_its_own_frame_is_found(hemi):
    """A scanner's frame has nothing to do with the design's: the part lies
    upside down and far off; the substrate-plane guesses must find it."""
    doc, surface = hemi
    truth = _sample(doc, 4000, seed=3)
    R, t = _rotation([1.0, 0.2, 0.1], 2.8), np.array([120.0, 40.0, -60.0])
    res = compare(truth @ R.T + t, doc, surface)
    assert res.to_dict()["distance_to_design"]["p95"] < 1e-4
    assert res.alignment.residual < 1e-4


def test_partial_coverage_and_outliers(hemi):
    doc, surface = hemi
    truth = _sample(doc, 6000, seed=4)
    part = truth[(truth[:, 1] > -5.0) & (truth[:, 2] > -12.0)]  # about a third
    rng = np.random.default_rng(5)
    lo, hi = truth.min(axis=0), truth.max(axis=0)
    junk = rng.uniform(lo, hi, (len(part) // 20, 3))  # 5 % stray points (a clamp, dust)
    R, t = _rotation([0.0, 0.6, 1.0], 0.25), np.array([-2.0, 1.5, 4.0])
    scan = np.vstack([part + rng.normal(0, 0.03, part.shape), junk]) @ R.T + t
    res = compare(scan, doc, surface)
    _offset_check(res, part, R, t)
    d = res.to_dict()
    assert d["centroid_coverage"] < 0.8
    # every ribbon crosses the joint at O, so each is seen, but not all of it
    assert min(r["nodes_covered"] / r["nodes"] for r in d["ribbons"]) < 0.5
    assert d["distance_to_design"]["max"] > 1.0  # the strays are reported, not hidden


def test_a_scan_of_another_design_scores_worse(hemi, parab):
    doc, surface = hemi
    rng = np.random.default_rng(6)
    own = _sample(doc, 4000, seed=7)
    other = _sample(parab[0], 4000, seed=7)
    a = compare(own + rng.normal(0, 0.05, own.shape), doc, surface).to_dict()
    b = compare(other + rng.normal(0, 0.05, other.shape), doc, surface).to_dict()
    for key in ("rms", "p95", "max"):
        assert b["distance_to_design"][key] > 3 * a["distance_to_design"][key]
    assert b["delta_C"] > a["delta_C"] + 0.01


def test_a_scan_that_does_not_overlap_is_refused(hemi):
    doc, surface = hemi
    # the same part in inches read as mm is a 25 times smaller thing
    with pytest.raises(ScanError, match="does not overlap") as info:
        compare(_sample(doc, 3000) / 25.4, doc, surface)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".obj"])
def test_meshes_are_read_and_sampled(hemi, tmp_path, suffix):
    path = tmp_path / f"scan{suffix}"
    _mesh(hemi[0]).export(path)
    pts = read_scan(path, max_points=2000)
    assert pts.shape == (2000, 3)
    assert compare(pts, *hemi).to_dict()["distance_to_design"]["max"] < 1e-4


def test_point_clouds_are_read(hemi, tmp_path):
    pts = _sample(hemi[0], 1500)
    xyz = tmp_path / "scan.xyz"
    np.savetxt(xyz, pts, header="x y z")
    assert np.allclose(read_scan(xyz), pts)
    ply = tmp_path / "cloud.ply"
    trimesh.PointCloud(pts).export(ply)
    assert np.allclose(read_scan(ply), pts)
    # a larger cloud is thinned to the sample count, with a fixed seed
    assert len(read_scan(xyz, max_points=500)) == 500


@pytest.mark.parametrize("name, text, match", [
    ("empty.xyz", "", "empty"),
    ("short.xyz", "1 2\n", "line 1 has 2 numbers"),
    ("words.xyz", "a b c\n", "line 1 is not numbers"),
    ("nan.xyz", "nan 0 0\n" * 20, "not a finite number"),
    ("few.xyz", "1 2 3\n", "at least 10"),
    ("same.xyz", "1 2 3\n" * 20, "same point"),
    ("junk.stl", "this is no mesh", "holds no geometry|cannot read"),
    ("scan.docx", "x", "unknown format"),
])
def test_hostile_scans_are_refused_in_one_line(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ScanError, match=match) as info:
        read_scan(path)
    assert "\n" not in str(info.value)
    assert name in str(info.value)


def test_a_missing_scan_is_refused(tmp_path):
    with pytest.raises(ScanError, match="no such file"):
        read_scan(tmp_path / "absent.stl")


def test_a_malformed_solve_document_names_the_field(hemi):
    doc = dict(hemi[0])
    with pytest.raises(ScanError, match="buckle-studio-solve"):
        check_solve_document({**doc, "format": "buckle-studio-design"})
    ribbons = [dict(r) for r in doc["ribbons"]]
    ribbons[2] = {**ribbons[2], "width": ribbons[2]["width"][:-3]}
    with pytest.raises(ScanError, match=r"ribbons\[2\]\.width has"):
        check_solve_document({**doc, "ribbons": ribbons})
    ribbons[2] = {k: v for k, v in doc["ribbons"][2].items() if k != "assembled"}
    with pytest.raises(ScanError, match=r"ribbons\[2\]\.assembled\.points"):
        check_solve_document({**doc, "ribbons": ribbons})


def test_a_caged_framework_scanned_in_another_frame():
    """Not a star: eight ribbons of a caged framework (caged-23), the scan
    turned 2.5 rad and moved 55 mm, with noise."""
    doc, surface = _solved("caged-23", elements=20)
    truth = _sample(doc, 5000, seed=8)
    R, t = _rotation([0.2, 1.0, 0.3], 2.5), np.array([50.0, -20.0, 10.0])
    rng = np.random.default_rng(9)
    res = compare((truth + rng.normal(0, 0.05, truth.shape)) @ R.T + t, doc, surface)
    _offset_check(res, truth, R, t)
    d = res.to_dict()
    assert 0.04 < d["distance_to_design"]["rms"] < 0.06
    assert d["delta_C"] == pytest.approx(d["delta_C_model"], abs=0.005)
