"""Fabrication files: precursor DXF, STL wedge bonding platforms, placement
sheet and report (paper Sec. 2.3, Fig. 1(d)). See docs/export.md.

The one entry point is :func:`export_all`; the modules hold the parts:
``document`` (reading the JSON documents), ``curves`` and ``outline`` (the flat
outlines), ``dxf`` and ``precursor`` (the laser cutter's drawing), ``wedges``
(the printed platforms), ``placement`` (bonding sites and prestrain), ``report``.
"""

from studio.export.bundle import ExportOptions, ExportSummary, export_all
from studio.export.document import DocumentError, load_design

__all__ = ["DocumentError", "ExportOptions", "ExportSummary", "export_all", "load_design"]
