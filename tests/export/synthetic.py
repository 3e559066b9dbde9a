"""Small design documents with analytic geometry, written to the design-JSON schema.

They are test inputs: export is checked against the closed-form areas, lengths
and end frames given here, never against its own output.

Conventions (DESIGN.md, eq. 3): the flat precursor lies in the YZ plane with
E1 = -X (the underside faces the substrate), E3 the flat tangent, E2 = E3 x E1;
the target's e1 is the surface's inward normal -F'/|F'|.
"""

from __future__ import annotations

import numpy as np

XHAT = np.array([1.0, 0.0, 0.0])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _end(name, k, S, target, prec3, e1, e3, E3):
    axis = np.cross(E3[k], e3[k])
    s = np.linalg.norm(axis)
    angle = float(np.arccos(np.clip(E3[k] @ e3[k], -1, 1)))
    axis = axis / s if s > 1e-12 else np.array([0.0, 1.0, 0.0])
    return {
        "name": name,
        "node": int(k if k >= 0 else len(S) + k),
        "S": float(S[k]),
        "target_point": target[k].tolist(),
        "precursor_point": prec3[k].tolist(),
        "displacement": (target[k] - prec3[k]).tolist(),
        "rotation": (angle * axis).tolist(),
        "axis": axis.tolist(),
        "incline": angle,
        "twist": 0.0,
    }


def ribbon_dict(index, S, centroid, width, target, e1, e3, width_full=None, angle=0.0):
    """A ribbon entry from its flat centroid (m, 2) in (Y, Z), widths and target frames."""
    m = len(S)
    t2 = np.gradient(centroid, S, axis=0)
    t2 = _unit(t2)
    prec3 = np.column_stack([np.zeros(m), centroid])
    E3 = np.column_stack([np.zeros(m), t2])
    E1 = np.tile(-XHAT, (m, 1))
    E2 = np.cross(E3, E1)
    e2 = np.cross(e3, e1)
    half = 0.5 * np.asarray(width)[:, None]
    left = centroid + half * E2[:, 1:]
    right = centroid - half * E2[:, 1:]
    rib = {
        "index": index,
        "angle": angle,
        "length": float(S[-1] - S[0]),
        "thickness": float((S[-1] - S[0]) / 900.0),
        "S": S.tolist(),
        "target": {
            "points": target.tolist(),
            "e1": e1.tolist(),
            "e2": e2.tolist(),
            "e3": e3.tolist(),
        },
        "width": np.asarray(width).tolist(),
        "precursor": {
            "points": prec3.tolist(),
            "E1": E1.tolist(),
            "E2": E2.tolist(),
            "E3": E3.tolist(),
            "beta": 0.0,
            "outline": {"left": left.tolist(), "right": right.tolist()},
        },
        "ends": [
            _end("L", 0, S, target, prec3, e1, e3, E3),
            _end("R", -1, S, target, prec3, e1, e3, E3),
        ],
    }
    if width_full is not None:
        rib["width_full"] = np.asarray(width_full).tolist()
    return rib


def cap_width(alpha, R, alpha0, n, a):
    """Eq. 8 on a spherical cap: w = pi rho / n, uniform in the central band."""
    alpha_c = 2.0 * a * alpha0
    return np.pi * R * np.maximum(np.abs(np.sin(alpha)), np.sin(alpha_c)) / n


def cap_area(R, alpha0, n, a):
    """Closed-form integral of eq. 8's width over one cap ribbon, mm^2."""
    ac = 2.0 * a * alpha0
    k = np.pi * R**2 / n
    return 2 * k * (np.cos(ac) - np.cos(alpha0)) + 2 * ac * k * np.sin(ac)


def wbar(S, Ls):
    """A smooth normalised width (w1 = 0.6 at the ends, 1 at the centre)."""
    return 1.0 - 0.4 * np.cos(np.pi * S / Ls) ** 2


def cap_ribbon(k, n, R=25.0, alpha0=np.pi / 3, a=0.05, m=601, sandwich=False):
    """Ribbon k of an n-fold star on a sphere cap of radius R, half angle alpha0.

    The target is the great-circle arc at azimuth phi = k pi / n; the flat
    precursor is straight, of the same length, through O.
    """
    phi = k * np.pi / n
    u = np.array([np.cos(phi), np.sin(phi)])
    Ls = 2 * R * alpha0
    S = np.linspace(0.0, Ls, m)
    alpha = S / R - alpha0
    u3 = np.array([0.0, *u])
    target = (R * (np.cos(alpha) - np.cos(alpha0)))[:, None] * XHAT + (R * np.sin(alpha))[
        :, None
    ] * u3
    e3 = -np.sin(alpha)[:, None] * XHAT + np.cos(alpha)[:, None] * u3
    e1 = -(np.cos(alpha)[:, None] * XHAT + np.sin(alpha)[:, None] * u3)
    centroid = (S - Ls / 2)[:, None] * u
    w = cap_width(alpha, R, alpha0, n, a)
    if sandwich:
        return ribbon_dict(k, S, centroid, w * wbar(S, Ls), target, e1, e3, w, angle=phi)
    return ribbon_dict(k, S, centroid, w, target, e1, e3, angle=phi)


def design_doc(ribbons, name="cap", sandwich=False):
    return {
        "format": "buckle-studio-design",
        "version": 1,
        "units": "mm",
        "surface": {"name": name},
        "strategy": {"name": "central", "n": len(ribbons), "width_variables": sandwich},
        "material": {"E": 2500.0, "nu": 0.34},
        "ribbons": ribbons,
    }


def star_design(n=8, R=25.0, alpha0=np.pi / 3, sandwich=False, name="cap"):
    return design_doc(
        [cap_ribbon(k, n, R, alpha0, sandwich=sandwich) for k in range(n)], name, sandwich
    )


def arc_ribbon(index=0, rho=15.0, sweep=np.pi * 10 / 9, width=3.0, m=121, start=-100.0,
               centre=(0.0, 0.0)):
    """A flat ribbon whose centroid is a circular arc (radius rho, constant width),
    laid flat also in the target (incline 0): for chord error and wedge checks."""
    t0 = np.radians(start)
    S = np.linspace(0.0, rho * sweep, m)
    th = t0 + S / rho
    centroid = np.asarray(centre) + rho * np.column_stack([np.cos(th), np.sin(th)])
    target = np.column_stack([np.zeros(m), centroid])
    e3 = np.column_stack([np.zeros(m), -np.sin(th), np.cos(th)])
    e1 = np.tile(-XHAT, (m, 1))
    return ribbon_dict(index, S, centroid, np.full(m, width), target, e1, e3)


def straight_ribbon(index, p0, p1, width, m=41):
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    L = np.linalg.norm(p1 - p0)
    S = np.linspace(0.0, L, m)
    centroid = p0 + (S / L)[:, None] * (p1 - p0)
    target = np.column_stack([np.zeros(m), centroid])
    t = (p1 - p0) / L
    e3 = np.tile([0.0, t[0], t[1]], (m, 1))
    e1 = np.tile(-XHAT, (m, 1))
    return ribbon_dict(index, S, centroid, np.full(m, width), target, e1, e3)


def holes_design():
    """A straight ribbon and an arc ribbon crossing it twice: their union has a hole."""
    return design_doc(
        [
            straight_ribbon(0, (-30.0, 0.0), (30.0, 0.0), 2.0),
            arc_ribbon(1, rho=15.0, sweep=np.radians(240.0), width=2.0, start=-30.0),
        ],
        name="holes",
    )


def solve_doc(design, shrink=0.97):
    """A solve document: the design plus an assembled shape (the target scaled in X)."""
    doc = {k: v for k, v in design.items()}
    ribs = []
    for r in design["ribbons"]:
        r = dict(r)
        pts = np.asarray(r["target"]["points"]) * np.array([shrink, 1.0, 1.0])
        r["assembled"] = {"points": pts.tolist(), "triads": []}
        r["errors"] = {"delta_C": 0.02, "delta_e3": 0.03, "delta_e1": 0.05, "delta_bar": 0.03}
        ribs.append(r)
    doc["ribbons"] = ribs
    doc["format"] = "buckle-studio-solve"
    # as studio solve writes them: a null where a measure is undefined, strain at the top
    doc["errors"] = {"delta_bar": 0.03, "delta_theta": None}
    doc["strain"] = {"per_element": [0.001, 0.004, 0.002], "max": 0.004}
    return doc


def optimize_doc(solve):
    history = [
        {"generation": g, "best": 0.2 / (g + 1), "mean": None if g == 2 else 0.3 / (g + 1)}
        for g in range(6)
    ]
    return {"best": {}, "history": history, "solve": solve}
