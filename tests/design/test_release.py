"""The release reading in the project file and on the command line."""

import json

import pytest

from studio.cli import main
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.errors import DesignError


def test_project_files_without_release_are_radial_and_frame_round_trips():
    doc = DesignDocument(design=CentralDesign(surface="hemisphere", release="frame"))
    data = json.loads(doc.to_json())
    assert data["strategy"]["release"] == "frame"
    assert DesignDocument.from_dict(data).design.release == "frame"
    del data["strategy"]["release"]
    assert DesignDocument.from_dict(data).design.release == "radial"
    data["strategy"]["release"] = "sideways"
    with pytest.raises(DesignError, match="release"):
        DesignDocument.from_dict(data)


def test_design_command_takes_the_release(tmp_path):
    out = tmp_path / "d.json"
    assert main(["design", "paraboloid", "--point", "8,-10", "--release", "frame",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["strategy"]["release"] == "frame"
    assert all(abs(e["twist"]) < 1e-9 for e in doc["ribbons"][0]["ends"])
