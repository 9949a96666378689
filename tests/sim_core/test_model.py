"""The one model (SPEC §2): closed-form checks, Euler kinematics, numpy ≡ CasADi."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.config import Scenario
from sim_core.frames import body_axis_i, control_to_inertial, inclination_azimuth, rot_ic_body
from sim_core.model import (
    ModelParams,
    bent_angle_for_dls,
    derivative,
    dls_for_bent_angle,
    hoist_gain,
    load_cell_wob,
)

S3 = [[0, 0, 0.2], [0.07, 0, 0.5], [0.2, 0.05, 0.8]]
PARAMS = ModelParams.from_scenario(Scenario(targets=S3))
angles = st.floats(-1.2, 1.2, allow_nan=False)


def euler(x, u, rop, dt, steps):
    for _ in range(steps):
        x = x + dt * derivative(x, u, PARAMS, rop)
    return x


def test_bent_motor_dls_from_one_bha_definition():
    # eq. 3.4: DLS = 2α/(L1+L2); α = 5.1°, L1 = 0.15, L2 = 0.085 → 0.7575 rad/m = 43.4 °/m
    assert math.isclose(PARAMS.dls_rad_m, 0.7575, abs_tol=1e-4)
    assert math.isclose(math.degrees(PARAMS.dls_rad_m), 43.4, abs_tol=0.05)
    assert math.isclose(PARAMS.alpha_rad, math.radians(5.1))


def test_rotary_drilling_stays_vertical():
    """TD at 60 RPM, bit drilling: over 0.1 m the hole stays within 1 mm of vertical."""
    rop = PARAMS.rop_m_s
    x = np.zeros(7)
    x[6] = 30.0
    steps = int(math.ceil(0.1 / (rop * 0.1)))
    x = euler(x, np.array([60.0, rop / PARAMS.k_hm_m_s_per_rpm]), rop, 0.1, steps)
    p = control_to_inertial(x[0:3])
    assert p[2] >= 0.0995
    assert math.hypot(p[0], p[1]) < 1e-3


def test_sliding_builds_inclination_at_dls_times_rop():
    """TD still at tool face 0 (bend north): inclination grows at DLS·ROP towards north."""
    rop = PARAMS.rop_m_s
    x = np.zeros(7)
    t = 100.0
    x = euler(x, np.array([0.0, 0.0]), rop, 0.1, int(t / 0.1))
    inc, az = inclination_azimuth(body_axis_i(x[4], x[5]))
    assert math.isclose(inc, PARAMS.dls_rad_m * rop * t, rel_tol=1e-9)
    assert math.isclose(az, 0.0, abs_tol=1e-12)
    p = control_to_inertial(x[0:3])
    assert p[0] > 0.0 and abs(p[1]) < 1e-12  # drifted north, not east


def test_sliding_at_tool_face_east_builds_east():
    rop = PARAMS.rop_m_s
    x = np.zeros(7)
    x[3] = math.pi / 2
    x = euler(x, np.array([0.0, 0.0]), rop, 0.1, 1000)
    p = control_to_inertial(x[0:3])
    assert p[1] > 0.0 and abs(p[0]) < 1e-6 * abs(p[1]) + 1e-12


def test_wob_spring():
    k_hm = hoist_gain(0.09, 0.3)
    assert math.isclose(k_hm, 0.09 / (60 * math.pi * 0.3))
    # in contact: Ṗ = K_wc·(k_hm·ω_hm − ROP)
    xd = derivative(np.zeros(7), np.array([0.0, 2.0]), PARAMS, 1e-3)
    assert math.isclose(xd[6], 1000.0 * (k_hm * 2.0 - 1e-3))
    # algebraic load cell: compression × K, never negative
    assert load_cell_wob(0.03, 0.0, PARAMS) == 30.0
    assert load_cell_wob(-0.01, 0.0, PARAMS) == 0.0


def test_wob_extra_build_is_linear_and_saturated():
    rop = PARAMS.rop_m_s
    x = np.zeros(7)
    q = []
    for wob in (20.0, 30.0, 40.0, 50.0, 80.0):
        x[6] = wob
        q.append(derivative(x, np.zeros(2), PARAMS, rop)[4])
    base = PARAMS.dls_rad_m * rop
    assert math.isclose(q[0], base) and math.isclose(q[1], base)
    assert math.isclose(q[2], base * 1.1, rel_tol=1e-9)  # +10 % at P_nom + 10 N
    assert math.isclose(q[3], base * 1.2, rel_tol=1e-9)  # +20 % at P_nom + 20 N
    assert math.isclose(q[4], q[3])  # saturated


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, st.floats(-2, 2), st.floats(0, 0.01), st.floats(0, 0.05))
def test_euler_rates_match_rotation_finite_difference(phi, theta, psi, td_rad_s, rop, wob):
    """Ṙ = R·[ω_b]× : the Euler rates of the model move R exactly as the body rate does."""
    x = np.array([0, 0, 0, phi, theta, psi, 30.0 + 1000 * wob])
    u = np.array([td_rad_s * 60 / (2 * math.pi), 0.0])
    xd = derivative(x, u, PARAMS, rop)
    q = PARAMS.dls_rad_m * rop + PARAMS.wob_build_k * min(max(x[6] - 30.0, 0), 20.0) * rop
    w_b = np.array([td_rad_s, q, 0.0])
    h = 1e-6
    r0 = rot_ic_body(phi, theta, psi)
    r1 = rot_ic_body(phi + h * xd[3], theta + h * xd[4], psi + h * xd[5])
    np.testing.assert_allclose((r1 - r0) / h, r0 @ _skew(w_b), atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(
    angles,
    angles,
    angles,
    st.floats(-60, 60),
    st.floats(-5, 5),
    st.floats(0, 0.01),
    st.floats(0, 80),
)
def test_numpy_and_casadi_give_the_same_derivative(phi, theta, psi, td, hm, rop, wob):
    x = np.array([0.01, -0.02, 0.03, phi, theta, psi, wob])
    u = np.array([td, hm])
    xs, us, rs = ca.SX.sym("x", 7), ca.SX.sym("u", 2), ca.SX.sym("r")
    f = ca.Function("f", [xs, us, rs], [derivative(xs, us, PARAMS, rs)])
    np.testing.assert_allclose(
        f(x, u, rop).full().ravel(), derivative(x, u, PARAMS, rop), rtol=1e-12, atol=1e-15
    )


def test_batched_numpy_matches_single_runs():
    rng = np.random.default_rng(3)
    xb = rng.normal(0, 0.5, (7, 5))
    ub = rng.normal(0, 10, (2, 5))
    out = derivative(xb, ub, PARAMS, 1e-3)
    for k in range(5):
        np.testing.assert_allclose(
            out[:, k], derivative(xb[:, k], ub[:, k], PARAMS, 1e-3), rtol=1e-12
        )


def test_bent_angle_dls_closed_form():
    alpha = math.radians(5.1)
    assert dls_for_bent_angle(alpha, 0.15, 0.085) == pytest.approx(0.7575, abs=1e-4)
    assert bent_angle_for_dls(0.7575, 0.15, 0.085) == pytest.approx(alpha, abs=1e-4)
    assert bent_angle_for_dls(0.7575, 0.15, 0.085, k_s=1.2) == pytest.approx(1.2 * alpha, abs=2e-4)
    assert bent_angle_for_dls(dls_for_bent_angle(0.07, 0.2, 0.1), 0.2, 0.1) == pytest.approx(0.07)
    with pytest.raises(ValueError):
        dls_for_bent_angle(alpha, 0.0, 0.0)
