"""Buckle Studio: inverse design of 3D surfaces made by buckling-guided assembly.

Units everywhere: mm, N, MPa, radians. The assembly platform is the YZ plane,
X points out of it.
"""

__version__ = "0.1.0"
