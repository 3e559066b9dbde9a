"""Geometrically nonlinear co-rotational beam finite elements: sections, the
element, the frame model and the nonlinear static solver. numpy/scipy/numba only."""
