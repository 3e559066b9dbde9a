"""The error measures (eqs. 9-12) against hand-computed values."""

import numpy as np
import pytest

from studio.assembly.errors import PAPER_WEIGHTS, mean_errors, shape_errors, torsion_angle

R = 25.0


def semicircle(m=61):
    """Great semicircle on the hemisphere with its section frames (e1 inward normal)."""
    S = np.linspace(0.0, np.pi * R, m)
    phi = S / R
    p = np.column_stack([R * np.sin(phi), np.zeros(m), -R * np.cos(phi)])
    e3 = np.column_stack([np.cos(phi), np.zeros(m), np.sin(phi)])
    e1 = -p / R
    return S, p, e1, e3


def test_shape_compared_with_itself_has_zero_error():
    S, p, e1, e3 = semicircle()
    err = shape_errors(S, p, e1, e3, p, e1, e3, center=np.zeros(3))
    assert err.delta == 0.0 and err.delta_C == 0.0 and err.delta_e3 == 0.0 and err.delta_e1 == 0.0


def test_rigid_offset_gives_the_hand_computed_delta_c():
    S, p, e1, e3 = semicircle()
    d = np.array([1.0, 2.0, -2.0])  # |d| = 3 mm
    err = shape_errors(S, p, e1, e3, p + d, e1, e3, center=np.zeros(3))
    # every node is R from the centre, every node moved by 3 mm: delta_C = 3/R
    assert err.delta_C == pytest.approx(3.0 / R, rel=1e-12)
    assert err.delta_e3 == 0.0 and err.delta_e1 == 0.0
    assert err.delta == pytest.approx(PAPER_WEIGHTS[0] * 3.0 / R, rel=1e-12)


def test_rigid_rotation_gives_the_chord_of_the_angle():
    S, p, e1, e3 = semicircle()
    a = 0.1
    c, s = np.cos(a), np.sin(a)
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # about X through the centre
    err = shape_errors(S, p, e1, e3, p @ rot.T, e1 @ rot.T, e3 @ rot.T, center=np.zeros(3))
    # a unit vector rotated by a about X moves by 2 sin(a/2) times its YZ part
    yz3 = np.linalg.norm(e3[:, 1:], axis=1)
    yz1 = np.linalg.norm(e1[:, 1:], axis=1)
    chord = 2 * np.sin(a / 2)
    assert err.delta_e3 == pytest.approx(chord * np.sqrt(np.mean(yz3**2)), rel=1e-12)
    assert err.delta_e1 == pytest.approx(chord * np.sqrt(np.mean(yz1**2)), rel=1e-12)
    assert err.delta_C == pytest.approx(err.delta_e1, rel=1e-12)  # p = -R e1


def test_weights_are_applied():
    S, p, e1, e3 = semicircle()
    err = shape_errors(S, p, e1, e3, p + [0, 0, 1.0], e1, e3, np.zeros(3), weights=(1.0, 0, 0))
    assert err.delta == pytest.approx(err.delta_C)


def test_torsion_angle_of_a_twisted_frame_on_a_circle():
    # a planar circle of radius R with the section rotated by a constant theta0
    # about the tangent: theta must come back as theta0, kappa* as 1/R
    S, p, e1_frenet, e3 = semicircle(401)
    e2_frenet = np.cross(e3, e1_frenet)
    th0 = 0.3
    e1 = np.cos(th0) * e1_frenet + np.sin(th0) * e2_frenet
    e2 = np.cross(e3, e1)
    theta, ks = torsion_angle(e1, e2, e3, S)
    assert np.allclose(theta, th0, atol=1e-4)
    assert np.allclose(ks, 1 / R, rtol=1e-4)


def test_mismatched_node_counts_are_refused():
    S, p, e1, e3 = semicircle()
    with pytest.raises(ValueError, match="nodes"):
        shape_errors(S, p, e1, e3, p[:-1], e1[:-1], e3[:-1], np.zeros(3))


def test_mean_errors_ignores_undefined_theta():
    S, p, e1, e3 = semicircle()
    a = shape_errors(S, p, e1, e3, p + [0, 0, 1.0], e1, e3, np.zeros(3))
    b = shape_errors(S, p, e1, e3, p + [0, 0, 3.0], e1, e3, np.zeros(3))
    m = mean_errors([a, b])
    assert m.delta_C == pytest.approx(2.0 / R)
    assert np.isnan(m.delta_theta)


def test_delta_theta_is_undefined_for_an_untwisted_target_and_hand_computed_otherwise():
    S, p, e1, e3 = semicircle(401)
    theta0 = np.zeros(len(S))
    err = shape_errors(S, p, e1, e3, p, e1, e3, np.zeros(3), target_theta=theta0)
    assert np.isnan(err.delta_theta)
    # target twisted by 0.2 rad everywhere, result untwisted: delta_theta = 1
    err = shape_errors(S, p, e1, e3, p, e1, e3, np.zeros(3), target_theta=theta0 + 0.2)
    assert err.delta_theta == pytest.approx(1.0, abs=1e-4)


def test_delta_theta_ignores_the_frenet_flip_of_an_inflection():
    # an untwisted meridian with an inflection: theta_target is 0 then pi
    S, p, e1, e3 = semicircle(401)
    flipped = np.where(S > S[-1] / 2, np.pi, 0.0)
    err = shape_errors(S, p, e1, e3, p, e1, e3, np.zeros(3), target_theta=flipped)
    assert np.isnan(err.delta_theta)
    # twisted by 0.2 rad on top of the flip: still delta_theta = 1 against an untwisted result
    err = shape_errors(S, p, e1, e3, p, e1, e3, np.zeros(3), target_theta=flipped + 0.2)
    assert err.delta_theta == pytest.approx(1.0, abs=1e-4)
