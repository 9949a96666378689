"""Frames and rotations (SPEC §1): axioms and the drilling conventions."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.frames import (
    bit_direction_i,
    bit_direction_i_xyz,
    bit_direction_ic,
    control_to_inertial,
    cross,
    inclination_azimuth,
    inertial_to_control,
    norm,
    roll_for_bend_direction,
    rot_ic_body,
    rot_y,
    tangent_from_inclination_azimuth,
    unwrap_near,
    wrap_to_pi,
)

ang = st.floats(-3.0, 3.0, allow_nan=False)
vec = st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=3)


@given(vec)
def test_inertial_control_round_trip(v):
    p = np.array(v)
    np.testing.assert_allclose(control_to_inertial(inertial_to_control(p)), p)
    # p_Ic = (z, y, −x): straight down in {I} is +x_c
    np.testing.assert_allclose(inertial_to_control(np.array([0, 0, 1.0])), [1, 0, 0])


@settings(max_examples=100)
@given(ang, st.floats(-1.4, 1.4), ang, st.floats(0, 0.3))
def test_bit_direction_is_the_matrix_product(phi, theta, psi, alpha):
    d = np.array(bit_direction_ic(phi, theta, psi, alpha))
    ref = rot_ic_body(phi, theta, psi) @ rot_y(alpha) @ np.array([1.0, 0, 0])
    np.testing.assert_allclose(d, ref, atol=1e-12)
    r = rot_ic_body(phi, theta, psi)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(r), 1.0, abs_tol=1e-12)


def test_tool_face_convention_near_vertical():
    a = math.radians(5.1)
    north = bit_direction_i(0.0, 0.0, 0.0, a)
    east = bit_direction_i(math.pi / 2, 0.0, 0.0, a)
    assert north[0] > 0 and abs(north[1]) < 1e-15  # φ = 0 points the bend north
    assert east[1] > 0 and abs(east[0]) < 1e-15  # φ = π/2 points it east
    inc, az = inclination_azimuth(east)
    assert math.isclose(inc, a) and math.isclose(az, math.pi / 2)


@given(st.floats(0.01, 3.1), st.floats(0, 6.28))
def test_inclination_azimuth_round_trip(inc, az):
    i2, a2 = inclination_azimuth(tangent_from_inclination_azimuth(inc, az))
    assert math.isclose(i2, inc, abs_tol=1e-9)
    assert abs(wrap_to_pi(a2 - az)) < 1e-9


@given(st.floats(-50, 50), st.floats(-50, 50))
def test_unwrap_near_picks_the_nearest_turn(angle, ref):
    u = unwrap_near(angle, ref)
    assert abs(u - ref) <= math.pi + 1e-9
    assert abs(wrap_to_pi(u - angle)) < 1e-9


@settings(max_examples=100)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-3.1, 3.1))
def test_roll_for_bend_direction_inverts_the_bend(theta, psi, phi):
    """The roll that points the bend along the bend direction of roll φ is φ itself."""
    r0 = rot_ic_body(0.0, theta, psi)
    bend_c = r0 @ np.array([0.0, math.sin(phi), -math.cos(phi)])
    assert abs(wrap_to_pi(roll_for_bend_direction(theta, psi, bend_c) - phi)) < 1e-9


@settings(max_examples=300)
@given(vec, st.floats(-1e3, 1e3, allow_nan=False), ang, ang, ang, st.floats(0.0, 0.2))
def test_the_loops_scalar_forms_give_numpys_numbers(v, a, phi, theta, psi, alpha):
    """The loop's cheaper forms are the same numbers, bit for bit (the golden runs rest on it)."""
    x = np.array(v, dtype=float)
    assert norm(x) == float(np.linalg.norm(x))
    assert wrap_to_pi(a) == float(wrap_to_pi(np.array(a)))  # a float: as numpy wraps it
    assert np.array_equal(
        np.array(bit_direction_i_xyz(phi, theta, psi, alpha)),
        bit_direction_i(phi, theta, psi, alpha),
    )


@settings(max_examples=300)
@given(vec, vec)
def test_cross_gives_numpys_numbers(a, b):
    x, y = np.array(a, dtype=float), np.array(b, dtype=float)
    got = cross(x, y)
    assert got.shape == (3,) and got.dtype == np.float64
    assert np.array_equal(got, np.cross(x, y))  # bit for bit
    assert np.array_equal(cross(list(a), tuple(b)), np.cross(x, y))


def test_rz_ry_is_the_matrix_product_to_the_bit():
    """Rz(ψ)·Ry(θ) written out is `rot_z @ rot_y` to the bit, signs of zeros included (they
    decide atan2's ±π in `roll_for_bend_direction`)."""
    from sim_core.frames import _rz_ry, rot_z

    special = [0.0, -0.0, math.pi, -math.pi, math.pi / 2, -math.pi / 2, 1e-300, -1e-310, 2.5]
    rng = np.random.default_rng(3)
    angles = special + list(rng.uniform(-4.0, 4.0, 200))
    for theta in angles:
        for psi in special + list(rng.uniform(-4.0, 4.0, 5)):
            got, ref = _rz_ry(theta, psi), rot_z(psi) @ rot_y(theta)
            assert np.array_equal(got, ref)
            assert np.array_equal(np.signbit(got), np.signbit(ref))
