"""Malformed design documents are refused by export in one line naming the
ribbon and field, before anything is written; huge sizes are bounded."""

import copy
import json
import time

import numpy as np
import pytest

from studio.cli import main
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.output import design_document
from studio.export import DocumentError, ExportOptions, export_all
from studio.export.dxf import Drawing, write_dxf

OPTS = ExportOptions(figure=False)


@pytest.fixture(scope="module")
def design():
    doc = DesignDocument(design=CentralDesign(surface="hemisphere", n_ribbons=4, elements=10))
    return json.loads(json.dumps(design_document(doc)))


def _set(doc, path, value):
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


CASES = [
    (("ribbons", 0), 5, "ribbons[0] must be an object, got int"),
    (("ribbons", 1, "index"), "a", "ribbons[1] is malformed: invalid literal for int()"),
    (("ribbons", 0, "precursor"), 5, "ribbons[0] is malformed:"),
    (("ribbons", 0, "ends"), [5], "ribbons[0] is malformed:"),
    (("ribbons", 0, "precursor", "outline", "left"), "x", "outline left: not numbers"),
    (("ribbons", 2, "precursor", "points", 3, 1), 1e9,
     "precursor points: 1e+09 mm is beyond the 10000 mm"),
    (("ribbons", 1, "precursor", "outline", "right", 2, 0), -2e4, "beyond the 10000 mm"),
    (("ribbons", 0, "target", "e2", 0), [0, 0, 0], "end L: e2 is a zero vector"),
    (("ribbons", 0, "target", "e1", -1), [0, 0, 1e-12], "end R: e1 is a zero vector"),
    (("ribbons", 3, "S", 4), 0.0, "ribbon 3: S must increase along the ribbon"),
    (("ribbons", 0, "precursor", "E2", 5), [0, 0, 0], "E2 vanishes at node 5"),
    (("ribbons",), [], "the document has no ribbons"),
]


@pytest.mark.parametrize("path, value, expect", CASES, ids=[c[2][:30] for c in CASES])
def test_malformed_documents_are_refused_before_writing(tmp_path, design, path, value, expect):
    doc = _set(design, path, value)
    t0 = time.perf_counter()
    with pytest.raises(DocumentError) as err:
        export_all(doc, tmp_path / "out", OPTS)
    assert time.perf_counter() - t0 < 10.0
    assert expect in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()


def test_a_frame_that_is_not_orthonormal(tmp_path, design):
    e3 = design["ribbons"][0]["target"]["e3"][0]
    doc = _set(design, ("ribbons", 0, "target", "e2", 0), e3)
    with pytest.raises(DocumentError, match="e1, e2, e3 are not orthonormal"):
        export_all(doc, tmp_path, OPTS)


def test_cli_one_line_for_a_malformed_document(tmp_path, capsys, design):
    src = tmp_path / "d.json"
    src.write_text(json.dumps(_set(design, ("ribbons", 0, "target", "e2", 0), [0, 0, 0])))
    assert main(["export", str(src), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"studio export: {src}: ribbon 0 end L: e2 is a zero vector"


def test_an_optimize_result_with_a_malformed_history_still_exports(tmp_path, design):
    summary = export_all({"solve": design, "history": 5}, tmp_path, OPTS)
    assert summary.data["history"] == 0 and (tmp_path / "precursor.dxf").is_file()


def test_a_long_outline_is_written_in_linear_time(tmp_path):
    """ezdxf appends LWPOLYLINE vertices one by one, copying its array each time."""
    import ezdxf

    t = np.linspace(0, 2 * np.pi, 90_000, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    d = Drawing()
    d.add_loop("CUT", ring)
    t0 = time.perf_counter()
    path = write_dxf(d, tmp_path / "long.dxf")
    assert time.perf_counter() - t0 < 20.0  # 40 s and more with the quadratic append
    pl = ezdxf.readfile(path).modelspace().query("LWPOLYLINE")[0]
    assert pl.closed and pl.dxf.layer == "CUT"
    assert np.array_equal(np.array(pl.get_points("xy")), ring)


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["--tolerance", "1e-12"], "--tolerance must be in [1e-05, 1], got 1e-12"),
        (["--tolerance", "nan"], "--tolerance must be in [1e-05, 1], got nan"),
        (["--kerf", "1e6"], "--kerf must be in [0, 5], got 1000000.0"),
        (["--kerf", "inf"], "--kerf must be in [0, 5], got inf"),
        (["--kerf", "-1"], "--kerf must be in [0, 5], got -1.0"),
        (["--min-thickness", "1e9"], "--min-thickness must be in [0, 1000]"),
        (["--bonding-length", "0"], "--bonding-length must be in (0, 1000]"),
        (["--bonding-length", "500"], "--bonding-length 500 mm at each end leaves nothing of "
                                      "ribbon"),
        (["--max-wedge-angle", "nan"], "--max-wedge-angle must be in (0, 180] degrees"),
    ],
)
def test_cli_export_options_are_bounded(tmp_path, capsys, design, argv, expect):
    src = tmp_path / "d.json"
    src.write_text(json.dumps(design))
    t0 = time.perf_counter()
    assert main(["export", str(src), "--out", str(tmp_path / "o"), "--no-figure", *argv]) == 2
    assert time.perf_counter() - t0 < 20.0
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and expect in err, err
    assert not (tmp_path / "o").exists()


def test_export_options_refuse_out_of_range_values_for_every_caller():
    from studio.export.bundle import OptionError

    with pytest.raises(OptionError, match=r"wedge_margin must be in \[0, 100\]") as err:
        ExportOptions(wedge_margin=-0.5)
    assert err.value.field == "wedge_margin"
    with pytest.raises(OptionError, match="bed_spacing"):
        ExportOptions(bed_spacing=float("nan"))
