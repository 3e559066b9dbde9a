"""Fabrication files: precursor DXF, STL wedge bonding platforms, placement
sheet and report."""
