"""The release path as a sequence of converged states: watch the assembly happen.

``release_path(document)`` solves a design's assembly from the flat precursor
(release fraction 0, the solver's load factor) to the assembled shape (1)
with the solver landing on a set of stops (``Options.stops``), and keeps, for
every ribbon of the whole design (the central strategy's one solved ribbon
turned to each copy, as the 3D view shows it; every ribbon of a caged or
sliced framework), at each kept fraction:

- node positions (mm) and section frames (columns e1, e2, e3);
- the solver's per-element fibre strain measure |axial| + |k_weak| t/2 +
  |k_strong| w/2 (dimensionless), recomputed from that state's own local
  deformations by the solver's element (``PathSolver.max_strain``);
- the height above the substrate of each section's lowest point (mm);
- the flags: sections below the substrate, and elements of two ribbons in
  contact.

Which fractions are kept (cheap to store, and exact enough in between): the
path is solved with stops every ``spacing`` (0.05) *and* at every midpoint;
where the straight-line interpolation of the two neighbours misses the
converged midpoint state by more than ``interp_tol`` (default 0.2 % of the
assembled design's size, about a pixel of a 500-pixel view) at any node, the
midpoint is kept and its two halves are checked the same way in the next
solve (at most ``max_rounds`` times); where it is within, the midpoint is
dropped and the slider and the animation interpolate there. So every
interpolated interval has been checked against a converged state at its
middle, not estimated. The interpolation is linear in fraction ** lead, the
solver's rotation factor (Options.rotation_lead = 0.5 when an end turns):
near 0 the ends' turn moves the shape as sqrt(fraction), which halvings of a
line in the fraction itself never met (straight in the fraction, the
hemisphere needed 27 states in 5 solves and left the two intervals next to 0
unresolved; in sqrt, 22 states in 2 solves, none left).

The substrate is the plane X = -t/2 (the flat precursor's centroid lies on
X = 0, its underside on the substrate). A section's lowest point is its
centroid lowered by t/2 |e1_X| + w/2 |e2_X| (the corner of its t x w
rectangle nearest the substrate; elements are straight, so the lowest point
of an element is one of its end sections' corners). A section is flagged
below the substrate when that point is more than ``substrate_tol`` (the
solver's own, 1e-3 of the mean element length) under it; the bonded ends
(the supports) sit on their wedges and are not tested.

Contact between ribbons: each element is its mid-surface quadrilateral (the
centroid at both nodes +- w/2 e2), split into two triangles, and a solid
plate t thick about it. Broad phase: a KD-tree of the elements' centres
(scipy.spatial.cKDTree), pairs whose bounding spheres, grown by t, overlap.
Narrow phase, vectorized over all candidate triangle pairs: the exact
distance d between the two mid-surface triangles (the 9 edge-edge and 6
vertex-face closest points, 0 where an edge pierces the other triangle) and
the direction u joining the closest points; the ribbons touch when d = 0 or
when their plates are not separated along u: d < t/2 (|n_a . u| + |n_b . u|)
(n the triangles' normals). Exact on the plates' faces; at their edges it
errs towards flagging. Pairs of ribbons that share a joint (nodes of
different ribbons at one place) are not tested near it: elements within an
arc length L_ex of the joint on both ribbons are excluded, with L_ex = h_max
/ tan(alpha/2) + t + the longest element there, h_max the largest half width
at the joint and alpha the smallest angle between two ribbons' arms at it in
that state (held >= 10 deg): how far from the joint two strips of those
widths crossing at that angle overlap by construction. Neighbours may meet
edge to edge: for this test each strip is narrowed at both edges by an
allowance (default t), since eq. 8's sector widths tile the surface and
neighbours' edges meet by design (the hemisphere's default design, which
assembles slightly inside its target, has them overlap by 0.04-0.09 mm at
the end of its path; t = 0.087 mm). Face-to-face contact and ribbons
crossing each other are found all the same.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from studio.assembly.simulate import SimulationError, ribbon_triads, simulate
from studio.geometry.errors import StudioInputError
from studio.mechanics.solver import Options, PathSolver

FORMAT = "studio-release-path"
VERSION = 1
#: first spacing of the stops (release fraction)
SPACING = 0.05
#: interpolation tolerance, fraction of the assembled design's size
INTERP_REL = 2e-3
#: halvings of an interval whose midpoint the interpolation misses
MAX_ROUNDS = 4
#: the smallest angle between two ribbons' arms the joint exclusion assumes
MIN_JOINT_ANGLE = math.radians(10.0)


class ReleaseCancelled(StudioInputError):
    """The computation of the release path was cancelled."""


@dataclass(frozen=True)
class ReleasePath:
    """Converged states along the release path of a whole design (mm, rad).

    Per ribbon k (the design's ribbon order), over the F kept fractions:
    ``points[k]`` (F, N_k, 3), ``triads[k]`` (F, N_k, 3, 3) columns e1, e2,
    e3, ``strain[k]`` (F, N_k - 1) per element (dimensionless), ``height[k]``
    (F, N_k) of each section's lowest point above the substrate, ``width[k]``
    (N_k,). Per state f: ``dips[f]`` (K, 3) rows (ribbon, node, height mm)
    of sections below the substrate, ``contacts[f]`` (K, 5) rows (ribbon a,
    element a, ribbon b, element b, distance mm between their mid-surfaces).
    """

    fractions: np.ndarray  # (F,) release fraction (the solver's load factor), 0 .. 1
    points: tuple[np.ndarray, ...]
    triads: tuple[np.ndarray, ...]
    strain: tuple[np.ndarray, ...]
    height: tuple[np.ndarray, ...]
    width: tuple[np.ndarray, ...]
    dips: tuple[np.ndarray, ...]
    contacts: tuple[np.ndarray, ...]
    thickness: float  # mm
    substrate_tol: float  # mm
    interp_tol: float  # mm
    #: the largest interpolation error measured at a dropped midpoint (mm)
    interp_error: float = 0.0
    #: intervals still above interp_tol after max_rounds (interpolated unchecked)
    unresolved: int = 0
    #: the miss measured at the midpoints of the intervals halved last (mm):
    #: their halves (the unresolved intervals) were not checked again
    unresolved_error: float = 0.0
    solves: int = 0  # path solves it took
    source: str = ""
    #: the interpolation's parameter is fraction ** lead: the solver's
    #: rotation factor (Options.rotation_lead, 0.5) when the ends turn, else 1
    lead: float = 1.0

    @property
    def n_states(self) -> int:
        return int(self.fractions.size)

    @property
    def dip_fractions(self) -> np.ndarray:
        """Fractions at which some section lies below the substrate."""
        return self.fractions[[len(d) > 0 for d in self.dips]]

    @property
    def contact_fractions(self) -> np.ndarray:
        """Fractions at which two ribbons touch."""
        return self.fractions[[len(c) > 0 for c in self.contacts]]

    def max_strain(self) -> np.ndarray:
        """(F,) the largest element strain of each state."""
        return np.max(np.stack([s.max(axis=1) for s in self.strain]), axis=0)

    def min_height(self) -> np.ndarray:
        """(F,) the lowest section height of each state (mm; supports included)."""
        return np.min(np.stack([h.min(axis=1) for h in self.height]), axis=0)

    def at(self, fraction: float) -> FrameState:
        """The shape at any fraction: a kept state, or the straight-line
        interpolation of the two kept around it (frames re-orthonormalized)."""
        f = float(np.clip(fraction, 0.0, 1.0))
        fr = self.fractions
        j = int(np.clip(np.searchsorted(fr, f, side="right") - 1, 0, fr.size - 1))
        if j == fr.size - 1 or abs(f - fr[j]) < 1e-12:
            return FrameState(f, j, tuple(p[j] for p in self.points),
                              tuple(t[j] for t in self.triads),
                              tuple(s[j] for s in self.strain), tuple(h[j] for h in self.height))
        a = _weight(f, fr[j], fr[j + 1], self.lead)

        def mix(arrays):
            return tuple((1.0 - a) * x[j] + a * x[j + 1] for x in arrays)

        tri = tuple(_orthonormal(t) for t in mix(self.triads))
        return FrameState(f, j if a < 0.5 else j + 1, mix(self.points), tri, mix(self.strain),
                          mix(self.height))

    def to_document(self) -> dict:
        """The states as JSON data (docs/path-json.md)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "units": {"length": "mm", "strain": "dimensionless", "fraction": "load factor 0..1"},
            "source": self.source,
            "thickness": self.thickness,
            "substrate": {"plane": "X = -thickness/2", "tolerance": self.substrate_tol},
            "interpolation": {"parameter": f"fraction ** {self.lead:g}",
                              "lead": self.lead,
                              "tolerance": self.interp_tol, "max_error": self.interp_error,
                              "unresolved_intervals": self.unresolved,
                              "unresolved_error": self.unresolved_error,
                              "solves": self.solves},
            "widths": [w.tolist() for w in self.width],
            "flags": {"below_substrate": self.dip_fractions.tolist(),
                      "contact": self.contact_fractions.tolist()},
            "states": [
                {
                    "fraction": float(self.fractions[f]),
                    "max_strain": float(max(s[f].max() for s in self.strain)),
                    "min_height": float(min(h[f].min() for h in self.height)),
                    "ribbons": [
                        {"points": self.points[k][f].tolist(),
                         "frames": self.triads[k][f].tolist(),
                         "strain": self.strain[k][f].tolist(),
                         "height": self.height[k][f].tolist()}
                        for k in range(len(self.points))
                    ],
                    "below_substrate": [[int(r), int(n), float(h)] for r, n, h in self.dips[f]],
                    "contacts": [[int(a), int(ea), int(b), int(eb), float(d)]
                                 for a, ea, b, eb, d in self.contacts[f]],
                }
                for f in range(self.n_states)
            ],
        }

    @classmethod
    def from_document(cls, data: dict) -> ReleasePath:
        """Read what :meth:`to_document` wrote; one-line StudioInputError naming
        the field that is wrong."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise StudioInputError(f"not a release path: 'format' must be {FORMAT!r}")
        if data.get("version") != VERSION:
            raise StudioInputError(f"release path 'version' {data.get('version')!r} is not "
                                   f"{VERSION}")
        try:
            states = data["states"]
            nr = len(data["widths"])

            def stack(key, k):
                return np.array([s["ribbons"][k][key] for s in states], dtype=float)

            return cls(
                fractions=np.array([s["fraction"] for s in states], dtype=float),
                points=tuple(stack("points", k) for k in range(nr)),
                triads=tuple(stack("frames", k) for k in range(nr)),
                strain=tuple(stack("strain", k) for k in range(nr)),
                height=tuple(stack("height", k) for k in range(nr)),
                width=tuple(np.array(w, dtype=float) for w in data["widths"]),
                dips=tuple(np.array(s["below_substrate"], dtype=float).reshape(-1, 3)
                           for s in states),
                contacts=tuple(np.array(s["contacts"], dtype=float).reshape(-1, 5)
                               for s in states),
                thickness=float(data["thickness"]),
                substrate_tol=float(data["substrate"]["tolerance"]),
                interp_tol=float(data["interpolation"]["tolerance"]),
                interp_error=float(data["interpolation"]["max_error"]),
                unresolved=int(data["interpolation"]["unresolved_intervals"]),
                unresolved_error=float(data["interpolation"]["unresolved_error"]),
                solves=int(data["interpolation"]["solves"]),
                lead=float(data["interpolation"]["lead"]),
                source=str(data.get("source", "")),
            )
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise StudioInputError(f"release path: missing or malformed field ({exc})") from None


@dataclass(frozen=True)
class FrameState:
    """The whole design at one release fraction (kept or interpolated)."""

    fraction: float
    nearest: int  # index of the nearest kept state (its flags apply)
    points: tuple[np.ndarray, ...]  # per ribbon (N_k, 3) mm
    triads: tuple[np.ndarray, ...]  # per ribbon (N_k, 3, 3)
    strain: tuple[np.ndarray, ...]  # per ribbon (N_k - 1,) dimensionless
    height: tuple[np.ndarray, ...]  # per ribbon (N_k,) mm


def _weight(f: float, lo: float, hi: float, lead: float) -> float:
    """Weight of the state at ``hi`` in the interpolation at ``f`` (lo <= f <= hi),
    linear in fraction ** lead: near 0 the ends' turn (the solver's rotation
    factor g = lam ** lead) moves the shape as sqrt(lam), which no halving
    of a straight line in lam follows."""
    if lead == 1.0:
        return (f - lo) / (hi - lo)
    return (f**lead - lo**lead) / (hi**lead - lo**lead)


def _orthonormal(t: np.ndarray) -> np.ndarray:
    """The nearest rotations (polar factor) of interpolated frames (..., 3, 3)."""
    u, _, vt = np.linalg.svd(t)
    return u @ vt


# ---------------------------------------------------------------- geometry
def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def segment_distance(p1, q1, p2, q2):
    """Closest points of segments p1q1 and p2q2 (..., 3), mm: (distance,
    point on the first, point on the second). Ericson, Real-Time Collision
    Detection, 5.1.9; the segments have nonzero length."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-12 * a * e, np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0,
                     np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    return np.linalg.norm(c1 - c2, axis=-1), c1, c2


def point_triangle(p, a, b, c):
    """Closest point of triangle abc to p (..., 3), mm (Ericson 5.1.5)."""
    ab, ac, ap, bp, cp = b - a, c - a, p - a, p - b, p - c
    d1, d2, d3, d4 = _dot(ab, ap), _dot(ac, ap), _dot(ab, bp), _dot(ac, bp)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        den = va + vb + vc
        out = a + (vb / den)[..., None] * ab + (vc / den)[..., None] * ac
        # regions in reverse priority: the earlier tests of Ericson's order win
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        m = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
        out = np.where(m[..., None], b + w[..., None] * (c - b), out)
        w = d2 / (d2 - d6)
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        out = np.where(m[..., None], a + w[..., None] * ac, out)
        out = np.where(((d6 >= 0) & (d5 <= d6))[..., None], c, out)
        v = d1 / (d1 - d3)
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        out = np.where(m[..., None], a + v[..., None] * ab, out)
        out = np.where(((d3 >= 0) & (d4 <= d3))[..., None], b, out)
        out = np.where(((d1 <= 0) & (d2 <= 0))[..., None], a, out)
    return out


def segment_crosses_triangle(p, q, a, b, c):
    """Whether segment pq meets triangle abc (..., 3) (Moeller-Trumbore)."""
    e1, e2, d = b - a, c - a, q - p
    h = np.cross(d, e2)
    det = _dot(e1, h)
    ok = np.abs(det) > 1e-14 * np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1) \
        * np.linalg.norm(d, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = p - a
        u = inv * _dot(s, h)
        qv = np.cross(s, e1)
        v = inv * _dot(d, qv)
        t = inv * _dot(e2, qv)
        return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)


def triangle_distance(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (P,) between triangles A[i] and B[i] (P, 3, 3) and the unit
    direction (P, 3) from A's closest point to B's (zero where they meet), mm."""
    edges = ((0, 1), (1, 2), (2, 0))
    ds, us = [], []
    for i, j in edges:
        for k, m in edges:
            d, c1, c2 = segment_distance(A[:, i], A[:, j], B[:, k], B[:, m])
            ds.append(d)
            us.append(c2 - c1)
    for v in range(3):
        c = point_triangle(A[:, v], B[:, 0], B[:, 1], B[:, 2])
        ds.append(np.linalg.norm(c - A[:, v], axis=1))
        us.append(c - A[:, v])
        c = point_triangle(B[:, v], A[:, 0], A[:, 1], A[:, 2])
        ds.append(np.linalg.norm(B[:, v] - c, axis=1))
        us.append(B[:, v] - c)
    D = np.stack(ds, axis=1)
    U = np.stack(us, axis=1)
    k = np.argmin(D, axis=1)
    d = D[np.arange(len(D)), k]
    u = U[np.arange(len(D)), k]
    cross = np.zeros(len(D), dtype=bool)
    for i, j in edges:
        cross |= segment_crosses_triangle(A[:, i], A[:, j], B[:, 0], B[:, 1], B[:, 2])
        cross |= segment_crosses_triangle(B[:, i], B[:, j], A[:, 0], A[:, 1], A[:, 2])
    d = np.where(cross, 0.0, d)
    n = np.linalg.norm(u, axis=1)
    u = np.where((n > 0)[:, None] & ~cross[:, None], u / np.maximum(n, 1e-300)[:, None], 0.0)
    return d, u


def _joints(points: list[np.ndarray], size: float) -> list[list[tuple[int, int]]]:
    """Groups (ribbon, node) of nodes of different ribbons at one place."""
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(points)])
    local = np.concatenate([np.arange(len(p)) for p in points])
    allp = np.vstack(points)
    pairs = cKDTree(allp).query_pairs(1e-9 * size + 1e-12, output_type="ndarray")
    pairs = pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]] if len(pairs) else pairs
    parent = np.arange(len(allp))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in pairs:  # union-find over the few coincident nodes, not node pairs at large
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[rb] = ra
    groups: dict[int, list[tuple[int, int]]] = {}
    for i in np.unique(pairs):
        groups.setdefault(root(i), []).append((int(owner[i]), int(local[i])))
    return [g for g in groups.values() if len({r for r, _ in g}) > 1]


def ribbon_contacts(points, triads, widths, arc, thickness: float,
                    joints: list[list[tuple[int, int]]] | None = None,
                    edge_allowance: float | None = None) -> np.ndarray:
    """Elements of different ribbons that touch (see the module docstring).

    points[k] (N_k, 3) mm, triads[k] (N_k, 3, 3), widths[k] (N_k,) mm, arc[k]
    (N_k,) reference arc length mm, thickness mm; joints: groups of (ribbon,
    node) that are one joint (default: found as coincident nodes);
    edge_allowance (mm, default the thickness): how far two neighbours' edges
    may meet side by side (each strip's half width is reduced by it, to no
    less than a tenth of it). Returns (K, 5) rows (ribbon a, element a,
    ribbon b, element b, distance mm between the reduced mid-surfaces).
    """
    allow = float(thickness) if edge_allowance is None else float(edge_allowance)
    quads, rib, elem, smid = [], [], [], []
    for k, (p, T, w) in enumerate(zip(points, triads, widths, strict=True)):
        half = 0.5 * np.asarray(w, dtype=float)
        h = np.maximum(half - allow, 0.1 * half)[:, None] * T[:, :, 1]
        lo, hi = p - h, p + h
        quads.append(np.stack([lo[:-1], hi[:-1], hi[1:], lo[1:]], axis=1))
        n = len(p) - 1
        rib.append(np.full(n, k))
        elem.append(np.arange(n))
        smid.append(0.5 * (arc[k][:-1] + arc[k][1:]))
    Q = np.concatenate(quads)  # (E, 4, 3)
    rib, elem, smid = np.concatenate(rib), np.concatenate(elem), np.concatenate(smid)
    centre = Q.mean(axis=1)
    radius = np.linalg.norm(Q - centre[:, None], axis=2).max(axis=1)
    t = float(thickness)
    size = float(np.ptp(np.vstack(points), axis=0).max())
    if joints is None:
        joints = _joints(list(points), size)
    pairs = cKDTree(centre).query_pairs(2.0 * radius.max() + t, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 5))
    a, b = pairs[:, 0], pairs[:, 1]
    keep = (rib[a] != rib[b]) & (np.linalg.norm(centre[a] - centre[b], axis=1)
                                 < radius[a] + radius[b] + t)
    a, b = a[keep], b[keep]
    for group in joints:
        members = {r: i for r, i in group}
        arms, half = [], 0.0
        for r, i in group:
            T = triads[r]
            half = max(half, 0.5 * float(widths[r][i]))
            e3 = T[i, :, 2]
            if i > 0:
                arms.append((r, -e3))
            if i < len(T) - 1:
                arms.append((r, e3))
        ang = [math.acos(float(np.clip(np.dot(u, v), -1.0, 1.0)))
               for x, (r1, u) in enumerate(arms) for (r2, v) in arms[x + 1:] if r1 != r2]
        alpha = max(min(ang) if ang else math.pi, MIN_JOINT_ANGLE)
        el_max = max(float(np.max(np.diff(arc[r]))) for r in members)
        lex = half / math.tan(0.5 * alpha) + t + el_max
        sj = np.array([arc[r][members[r]] if r in members else np.nan
                       for r in range(len(points))])
        near = np.abs(smid - sj[rib]) < lex  # NaN (not a member) compares False
        keep = ~(near[a] & near[b])
        a, b = a[keep], b[keep]
    if len(a) == 0:
        return np.zeros((0, 5))
    # two triangles per quad: (0, 1, 2) and (0, 2, 3); all four pairings
    tris = np.stack([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]], axis=1)  # (E, 2, 3, 3)
    ia = np.repeat(a, 4)
    ib = np.repeat(b, 4)
    ta = np.tile([0, 0, 1, 1], len(a))
    tb = np.tile([0, 1, 0, 1], len(a))
    TA, TB = tris[ia, ta], tris[ib, tb]
    d, u = triangle_distance(TA, TB)
    na = np.cross(TA[:, 1] - TA[:, 0], TA[:, 2] - TA[:, 0])
    nb = np.cross(TB[:, 1] - TB[:, 0], TB[:, 2] - TB[:, 0])
    na /= np.linalg.norm(na, axis=1)[:, None]
    nb /= np.linalg.norm(nb, axis=1)[:, None]
    reach = 0.5 * t * (np.abs(_dot(na, u)) + np.abs(_dot(nb, u)))
    touch = (d <= 1e-12 * size) | (d < reach)
    dmin = np.full(len(a), np.inf)
    np.minimum.at(dmin, np.repeat(np.arange(len(a)), 4)[touch], d[touch])
    hit = np.isfinite(dmin)
    return np.column_stack([rib[a[hit]], elem[a[hit]], rib[b[hit]], elem[b[hit]], dmin[hit]])


def section_heights(points: np.ndarray, triads: np.ndarray, width: np.ndarray,
                    thickness: float) -> np.ndarray:
    """Height (mm) above the substrate (X = -t/2) of each section's lowest
    corner: X - t/2 |e1_X| - w/2 |e2_X| + t/2."""
    return (points[:, 0] - 0.5 * thickness * np.abs(triads[:, 0, 0])
            - 0.5 * width * np.abs(triads[:, 0, 1]) + 0.5 * thickness)


def state_flags(points, triads, widths, arc, thickness: float, held, substrate_tol: float,
                joints=None) -> tuple[np.ndarray, np.ndarray]:
    """The flags of one state of the whole design (see the module docstring).

    Per ribbon k: points (N_k, 3) mm, triads (N_k, 3, 3), widths (N_k,) mm,
    arc (N_k,) reference arc length mm, held (N_k,) bool: bonded ends (not
    tested against the substrate). Returns (dips (K, 3) rows ribbon, node,
    height mm; contacts (K, 5) as ribbon_contacts).
    """
    rows = []
    for k, (p, T, w, h_) in enumerate(zip(points, triads, widths, held, strict=True)):
        h = section_heights(p, T, w, thickness)
        low = np.flatnonzero((h < -substrate_tol) & ~np.asarray(h_, dtype=bool))
        rows.append(np.column_stack([np.full(low.size, k), low, h[low]]))
    dips = np.vstack(rows) if rows else np.zeros((0, 3))
    return dips, ribbon_contacts(points, triads, widths, arc, thickness, joints)


# ------------------------------------------------------------------ states
class _State:
    """The solver's arrays at one state, in the shape ribbon_triads reads."""

    def __init__(self, positions, triads, T0):
        self.positions = positions
        self.triads = triads
        self.rotations = np.einsum("nij,nkj->nik", triads, T0)  # Rg = T T0^T


def _rotation_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def release_path(design, *, surface=None, spacing: float = SPACING,
                 interp_tol: float | None = None, max_rounds: int = MAX_ROUNDS,
                 options: Options | None = None,
                 progress: Callable[[float, str], None] | None = None,
                 cancel: Callable[[], bool] | None = None) -> ReleasePath:
    """The converged states of a design's release path (see the module docstring).

    ``design``: a project document or a strategy's design; ``spacing`` the
    first stops' spacing (release fraction); ``interp_tol`` (mm) the
    interpolation tolerance (default 0.2 % of the assembled design's size);
    ``progress(fraction done 0..1, what)`` and ``cancel()`` are polled (the
    latter once per solver step). Raises SimulationError (design or solver)
    or ReleaseCancelled.
    """
    if not 0.0 < spacing <= 0.5:
        raise StudioInputError(f"release path spacing {spacing!r} must be in (0, 0.5]")
    base = options or Options()
    if cancel is not None:
        base = dataclasses.replace(base, cancel=cancel)

    def report(x, what):
        if progress is not None:
            progress(float(x), what)
        if cancel is not None and cancel():
            raise ReleaseCancelled("release path cancelled")

    n = max(1, round(1.0 / spacing))
    kept = {round(i / n, 12) for i in range(1, n)}
    grid = sorted(kept | {0.0, 1.0})
    todo = [(grid[i], grid[i + 1]) for i in range(len(grid) - 1)]
    tol = interp_tol
    worst, unresolved, unresolved_error, solves = 0.0, 0, 0.0, 0
    lead = None
    for rnd in range(max_rounds + 1):
        mids = {round(0.5 * (lo + hi), 12): (lo, hi) for lo, hi in todo}
        stops = tuple(sorted(kept | set(mids)))
        report(0.8 * rnd / (max_rounds + 1), f"solving the path at {len(stops) + 1} fractions")
        try:
            sim = simulate(design, surface=surface, options=dataclasses.replace(base, stops=stops))
        except SimulationError:
            if cancel is not None and cancel():
                raise ReleaseCancelled("release path cancelled") from None
            raise
        solves += 1
        sol = sim.solution
        T0 = np.einsum("nji,njk->nik", sol.rotations, sol.triads)  # R^T T
        snap = {s.load_factor: s for s in sol.snapshots}
        missing = [s for s in stops if s not in snap]
        if missing:
            raise SimulationError(f"the solver did not land on release fraction {missing[0]:g}",
                                  "solver", missing[0])
        pos = {0.0: sim.model.nodes, 1.0: sol.positions}
        pos.update({f: s.positions for f, s in snap.items()})
        if tol is None:
            tol = INTERP_REL * float(np.ptp(sol.positions, axis=0).max())
        if lead is None:
            lead = PathSolver(sim.model, base).lead  # 1 when no end turns
        nxt, missed = [], 0.0
        for m, (lo, hi) in mids.items():
            a = _weight(m, lo, hi, lead)
            err = float(np.abs(pos[m] - ((1.0 - a) * pos[lo] + a * pos[hi])).max())
            if err <= tol:
                worst = max(worst, err)
            else:
                kept.add(m)
                missed = max(missed, err)
                nxt += [(lo, m), (m, hi)]
        todo = nxt
        if not todo:
            break
    else:
        unresolved, unresolved_error = len(todo), missed
    fractions = np.array([0.0, *sorted(kept), 1.0])
    build, parts, model = sim.build, sim.parts, sim.model
    ev = PathSolver(model, base)
    triads0 = ev.p.T0
    states = [_State(model.nodes, triads0, T0)]
    states += [_State(snap[f].positions, snap[f].triads, T0) for f in fractions[1:-1]]
    states.append(_State(sol.positions, sol.triads, T0))
    starts = np.concatenate([[0], np.cumsum([len(p) - 1 for p in parts])])
    slot = {r: k for k, r in enumerate(build.solved)}
    o = np.array([0.0, *build.center])
    t = float(build.ribbons[build.solved[0]].precursor.thickness)
    widths = tuple(np.asarray(build.ribbons[c.source].precursor.width, float)
                   for c in build.copies)
    arcs = [np.asarray(build.ribbons[c.source].precursor.S, float) for c in build.copies]
    support = np.zeros(model.n_nodes, dtype=bool)
    support[[s.node for s in model.supports]] = True
    nr = len(build.copies)
    P = [[] for _ in range(nr)]
    TT = [[] for _ in range(nr)]
    ST = [[] for _ in range(nr)]
    H = [[] for _ in range(nr)]
    dips, contacts = [], []
    size = float(np.ptp(sol.positions, axis=0).max())
    joints = None
    stol = ev.sub_tol
    for f, st in enumerate(states):
        report(0.8 + 0.2 * f / len(states), f"strain, heights and contacts at {fractions[f]:.3g}")
        ev.x[:] = st.positions
        ev.Rg[:] = st.rotations
        ev.assemble(want_k=False)
        strain = ev.max_strain()
        tri = ribbon_triads(build, st, parts)
        pts_f, tri_f, held = [], [], []
        for k, copy in enumerate(build.copies):
            s = slot[copy.source]
            nodes = parts[s]
            R = _rotation_x(copy.angle)
            p = (st.positions[nodes] - o) @ R.T + o
            T = np.einsum("ij,njk->nik", R, tri[s])
            h = section_heights(p, T, widths[k], t)
            P[k].append(p)
            TT[k].append(T)
            ST[k].append(strain[starts[s]:starts[s + 1]])
            H[k].append(h)
            pts_f.append(p)
            tri_f.append(T)
            held.append(support[nodes])
        if joints is None:
            joints = _joints(pts_f, size)
        d, c = state_flags(pts_f, tri_f, widths, arcs, t, held, stol, joints)
        dips.append(d)
        contacts.append(c)
    report(1.0, "done")
    surf = getattr(sim.design, "surface", "")
    name = surf if isinstance(surf, str) else getattr(surf, "name", "") or ""
    return ReleasePath(
        fractions=fractions, points=tuple(np.array(x) for x in P),
        triads=tuple(np.array(x) for x in TT), strain=tuple(np.array(x) for x in ST),
        height=tuple(np.array(x) for x in H), width=widths, dips=tuple(dips),
        contacts=tuple(contacts), thickness=t, substrate_tol=float(stol),
        interp_tol=float(tol), interp_error=worst, unresolved=unresolved,
        unresolved_error=float(unresolved_error), solves=solves, lead=float(lead),
        source=str(name),
    )
