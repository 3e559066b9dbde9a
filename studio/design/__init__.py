"""Discretization strategies, target ribbons, the flat precursor and its end
loads, and the design document with its file format. Imports studio.geometry."""
