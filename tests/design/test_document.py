"""The project file: round trip and clear errors for malformed files."""

from __future__ import annotations

import json

import pytest

from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.errors import DesignError
from studio.design.material import Material


@pytest.fixture
def doc():
    design = CentralDesign(
        surface="paraboloid", n_ribbons=6, points=((3.0, -11.0), (1.5, -5.0)),
        central_fraction=0.04, thickness=0.07, widths=(0.4, 0.7),
        material=Material(E=3000.0, nu=0.3), elements=40,
    )
    return DesignDocument(design=design, weights={"w_C": 0.6, "w_e3": 0.2, "w_e1": 0.2})


def test_round_trip(doc):
    text = doc.to_json()
    data = json.loads(text)
    assert data["format"] == "buckle-studio-project" and data["version"] == 1
    assert data["strategy"]["points"] == [[3.0, -11.0], [1.5, -5.0]]
    assert data["mesh"] == {"elements": 40}
    back = DesignDocument.from_json(text)
    assert back == doc
    assert back.design.points == ((3.0, -11.0), (1.5, -5.0))
    assert back.material == Material(E=3000.0, nu=0.3)
    assert hash(back) == hash(doc)


def test_defaults_round_trip():
    doc = DesignDocument(design=CentralDesign(surface="hemisphere"))
    back = DesignDocument.from_json(doc.to_json())
    assert back == doc
    assert back.weights == {"w_C": 0.5, "w_e3": 0.25, "w_e1": 0.25}
    assert back.design.thickness == "Ls/900" and back.design.points is None


def _broken(doc, edit):
    data = json.loads(doc.to_json())
    edit(data)
    return json.dumps(data)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.pop("strategy"), "missing field strategy"),
        (lambda d: d["strategy"].pop("n_ribbons"), "missing field strategy.n_ribbons"),
        (lambda d: d.update(version=2), "version 2 is newer"),
        (lambda d: d.update(version="1"), "version must be an integer"),
        (lambda d: d.update(format="something-else"), "format must be 'buckle-studio-project'"),
        (lambda d: d["strategy"].update(points=[[1.0, "a"]]), r"strategy.points\[0\]\[1\]"),
        (lambda d: d["strategy"].update(points=[[1.0]]), r"strategy.points\[0\] must be \[y, z\]"),
        (lambda d: d["strategy"].update(n_ribbons=8.5), "strategy.n_ribbons must be an integer"),
        (lambda d: d["material"].update(E="stiff"), "material.E must be a finite number"),
        (lambda d: d["mesh"].update(elements=True), "mesh.elements must be an integer"),
        (lambda d: d["strategy"].update(widths=[0.5]), r"strategy.widths must be \[w1, w2\]"),
        (lambda d: d["strategy"].update(name="woven"),
         "strategy.name: strategy 'woven' is not known"),
        (lambda d: d.update(surface="nope"), "surface: unknown preset 'nope'"),
        (lambda d: d.update(surface=3), "surface must be a string or an object"),
        (lambda d: d["weights"].update(w_X=1.0), "unknown keys"),
    ],
)
def test_malformed(doc, edit, message):
    with pytest.raises(DesignError, match=message):
        DesignDocument.from_json(_broken(doc, edit))


def test_not_json_and_not_object():
    with pytest.raises(DesignError, match="not valid JSON"):
        DesignDocument.from_json("{nope")
    with pytest.raises(DesignError, match="top level must be a JSON object"):
        DesignDocument.from_json("[1, 2]")


def test_bad_design_values():
    with pytest.raises(DesignError, match="central_fraction"):
        CentralDesign(central_fraction=0.6)
    with pytest.raises(DesignError, match="n_ribbons"):
        CentralDesign(n_ribbons=0)
    with pytest.raises(DesignError, match="nu"):
        Material(nu=0.5)
