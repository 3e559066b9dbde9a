"""Shared inputs for the export tests: synthetic documents (tests/export/synthetic.py)
and their exports, written once per session to keep the suite quick."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import synthetic as sy

from studio.export import ExportOptions, export_all


@pytest.fixture(scope="session")
def star_doc():
    return sy.star_design(n=8, alpha0=np.pi / 3)


@pytest.fixture(scope="session")
def sandwich_doc():
    return sy.star_design(n=8, alpha0=np.pi / 3, sandwich=True)


@pytest.fixture(scope="session")
def hemisphere_doc():
    return sy.star_design(n=8, alpha0=np.pi / 2, name="hemisphere")


@pytest.fixture(scope="session")
def star_export(tmp_path_factory, star_doc):
    out = tmp_path_factory.mktemp("star")
    return out, export_all(star_doc, out, ExportOptions(figure=False))


@pytest.fixture(scope="session")
def sandwich_export(tmp_path_factory, sandwich_doc):
    out = tmp_path_factory.mktemp("sandwich")
    return out, export_all(sy.optimize_doc(sy.solve_doc(sandwich_doc)), out, ExportOptions())


@pytest.fixture(scope="session")
def hemisphere_export(tmp_path_factory, hemisphere_doc):
    out = tmp_path_factory.mktemp("hemisphere")
    return out, export_all(hemisphere_doc, out, ExportOptions(figure=False))
