"""From a built framework (ribbons + joints) to one frame model.

Every solved ribbon becomes a chain of two-node elements as in
``ribbon_model``; the nodes a joint names are merged into one node, which
makes the joint rigid (a shared node's six DOFs carry every ribbon's end
section, so the angles between the ribbons there are kept). Every bonded end
is a clamped support moved and turned to its wedge state. A build that
solves one ribbon with no joint (the central strategy) is that ribbon's model.
"""

from __future__ import annotations

import numpy as np

from studio.assembly.frame import ribbon_model
from studio.design.material import Material
from studio.design.strategy import FrameworkBuild
from studio.mechanics.model import FrameModel, Support, rectangle_section


def framework_model(build: FrameworkBuild, material: Material
                    ) -> tuple[FrameModel, tuple[np.ndarray, ...]]:
    """The frame model of a build's solved ribbons and, per solved ribbon, the
    model's node index of each of its nodes (mm, MPa)."""
    if len(build.solved) == 1 and not build.joints:
        rib = build.ribbons[build.solved[0]]
        model = ribbon_model(rib, material)
        return model, (np.arange(model.n_nodes),)
    slot = {r: k for k, r in enumerate(build.solved)}
    merged: dict[tuple[int, int], tuple[int, int]] = {}
    for joint in build.joints:
        first = joint.members[0]
        for m in joint.members[1:]:
            merged[(slot[m[0]], m[1])] = (slot[first[0]], first[1])
    maps: list[np.ndarray] = []
    nodes, elements, e1s, widths = [], [], [], []
    count = 0
    for k, r in enumerate(build.solved):
        p = build.ribbons[r].precursor
        m = np.empty(len(p.S), dtype=np.int64)
        for i in range(len(p.S)):
            if (k, i) in merged:
                kk, ii = merged[(k, i)]
                m[i] = maps[kk][ii]
            else:
                m[i] = count
                count += 1
        own = np.array([(k, i) not in merged for i in range(len(p.S))])
        nodes.append(np.asarray(p.points, float)[own])
        maps.append(m)
        elements.append(np.column_stack([m[:-1], m[1:]]))
        e1 = 0.5 * (p.E1[:-1] + p.E1[1:])
        e1s.append(e1 / np.linalg.norm(e1, axis=1)[:, None])
        widths.append(0.5 * (p.width[:-1] + p.width[1:]))
    thickness = build.ribbons[build.solved[0]].precursor.thickness
    sec = rectangle_section(np.concatenate(widths), thickness, material.E, material.nu)
    supports = tuple(
        Support(node=int(maps[k][end.node]), displacement=np.asarray(end.displacement, float),
                rotation=np.asarray(end.rotation, float))
        for k, r in enumerate(build.solved) for end in build.ribbons[r].ends
    )
    model = FrameModel(nodes=np.concatenate(nodes), elements=np.concatenate(elements),
                       e1=np.concatenate(e1s), supports=supports, **sec)
    return model, tuple(maps)
