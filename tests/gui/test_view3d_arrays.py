"""The 3D view's stacked strip arrays (one set of array operations for all
ribbons of a live update) equal the ribbon-by-ribbon construction."""

from __future__ import annotations

import dataclasses

import numpy as np

from studio.gui.view3d import (
    RibbonDraw,
    _strips_one_by_one,
    strip_arrays,
    thin_layer_arrays,
    thin_layer_ribbons,
)


def _ribbons(count: int, nodes: int, seed: int, full: bool) -> list[RibbonDraw]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        s = np.linspace(0.0, 1.0, nodes)
        # a bent, twisted strip: its normals vary along it and between ribbons
        p = np.column_stack([10 * np.sin(np.pi * s) + k, 30 * s, 3 * s**2 * (k + 1)])
        e2 = np.column_stack([np.zeros(nodes), np.cos(s + k), np.sin(s + k)])
        w = 2.0 + rng.random(nodes)
        out.append(RibbonDraw(points=p + 1e-3 * rng.standard_normal(p.shape), e2=e2,
                              width=w, u1=rng.random(nodes),
                              width_full=2 * w if full else None))
    return out


def test_stacked_strips_equal_the_ribbon_by_ribbon_ones_to_the_bit():
    ribbons = _ribbons(8, 61, 1, full=True)
    fast = strip_arrays(ribbons)
    slow = _strips_one_by_one(ribbons)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    # the thin layer: its offset strips, stacked, against the per-ribbon path
    fast = thin_layer_arrays(ribbons)
    slow = _strips_one_by_one(thin_layer_ribbons(ribbons))
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)


def test_ribbons_of_different_lengths_and_no_thin_layer_are_drawn_too():
    ribbons = _ribbons(3, 41, 2, full=False) + _ribbons(2, 17, 3, full=False)
    points, faces, u1, normals = strip_arrays(ribbons)
    assert len(points) == len(u1) == len(normals) == 2 * (3 * 41 + 2 * 17)
    assert len(faces) == 5 * (3 * 40 + 2 * 16)
    assert thin_layer_arrays(ribbons) is None
    mixed = [dataclasses.replace(ribbons[0], width_full=ribbons[0].width), *ribbons[1:]]
    thin = thin_layer_arrays(mixed)
    assert len(thin[0]) == 2 * 41  # only the ribbon that has a full width
