"""``studio solve ... --path-json`` and ``--animation``: the release path's
states for scripts, and its GIF/MP4."""

from __future__ import annotations

import json

import numpy as np
import pytest

from studio.assembly.path_states import ReleasePath
from studio.cli import main


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    d = tmp_path_factory.mktemp("path")
    out, path = d / "solve.json", d / "path.json"
    assert main(["solve", "hemisphere", "--elements", "40", "--json", str(out),
                 "--path-json", str(path)]) == 0
    return json.loads(out.read_text()), json.loads(path.read_text())


def test_path_json_round_trip_ends_at_the_solved_shape(solved):
    out, data = solved
    assert data["format"] == "studio-release-path" and data["version"] == 1
    rp = ReleasePath.from_document(data)
    assert rp.fractions[0] == 0.0 and rp.fractions[-1] == 1.0
    assert rp.n_states == len(data["states"]) >= 20
    for k, r in enumerate(out["ribbons"]):
        np.testing.assert_allclose(rp.points[k][-1], np.array(r["assembled"]["points"]),
                                   atol=1e-9)
    assert rp.max_strain()[-1] == pytest.approx(out["strain"]["max"], rel=1e-9)
    assert data["flags"] == {"below_substrate": [], "contact": []}
    # what a script reads: every state names its fraction and carries each ribbon's arrays
    s = data["states"][len(data["states"]) // 2]
    assert set(s) >= {"fraction", "ribbons", "below_substrate", "contacts", "max_strain",
                      "min_height"}
    assert set(s["ribbons"][0]) == {"points", "frames", "strain", "height"}
    assert len(s["ribbons"][0]["strain"]) == len(s["ribbons"][0]["points"]) - 1 == 40
    # written twice from the same file, the same document
    assert ReleasePath.from_document(json.loads(json.dumps(rp.to_document()))).to_document() \
        == rp.to_document()


def test_animation_gif_has_the_frames_asked_for(tmp_path):
    imageio = pytest.importorskip("imageio.v3")
    pytest.importorskip("pyvista")
    gif = tmp_path / "release.gif"
    assert main(["solve", "hemisphere", "--elements", "30", "--animation", str(gif),
                 "--frames", "7", "--animation-colour", "height"]) == 0
    frames = imageio.imread(gif, index=None)
    assert frames.shape[0] == 7
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert np.abs(first - last).mean() > 1.0  # the flat star and the dome differ
    assert first[..., :3].std() > 5.0  # not a blank frame


def test_animation_mp4(tmp_path):
    imageio = pytest.importorskip("imageio.v3")
    pytest.importorskip("imageio_ffmpeg")
    mp4 = tmp_path / "release.mp4"
    assert main(["solve", "hemisphere", "--elements", "30", "--animation", str(mp4),
                 "--frames", "5"]) == 0
    assert sum(1 for _ in imageio.imiter(mp4)) == 5


def test_bad_animation_target_is_one_line(tmp_path, capsys):
    assert main(["solve", "hemisphere", "--animation", str(tmp_path / "a.avi")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--animation" in err[0] and ".gif or .mp4" in err[0]


def test_path_json_to_stdout_over_the_summary_is_refused_before_solving(capsys):
    assert main(["solve", "hemisphere", "--path-json", "-"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--path-json -" in err[0]
    assert main(["solve", "hemisphere", "--animation", "a.gif", "--frames", "1"]) == 2
    assert "--frames 1" in capsys.readouterr().err

