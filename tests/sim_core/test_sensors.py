"""Sensors (SPEC §4): both IMU modes, bias, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.config import NoiseConfig
from sim_core.frames import rot_ic_body
from sim_core.kernels import jit_available
from sim_core.sensors import IMU, euler_from_rotation, gravity_tilt_angles, load_cell_volts, triad

small = st.floats(-0.7, 0.7)


@settings(max_examples=60)
@given(st.floats(-3, 3), small, small)
def test_thesis_imu_without_bias_returns_the_true_tilt(phi, theta, psi):
    th, ps = gravity_tilt_angles(phi, theta, psi, (0.0, 0.0, 0.0))
    assert math.isclose(th, theta, abs_tol=1e-12) and math.isclose(ps, psi, abs_tol=1e-12)


def test_thesis_imu_bias_tilts_by_about_the_bias():
    th, ps = gravity_tilt_angles(0.0, 0.0, 0.0, (0.0, 0.05, 0.05))
    # v = (1, 0.05, 0.05): θ = atan2(v_z, v_x), ψ = −asin(v_y/|v|)
    assert math.isclose(th, math.atan(0.05), rel_tol=1e-12)
    assert math.isclose(ps, -math.asin(0.05 / math.sqrt(1.005)), rel_tol=1e-12)


@settings(max_examples=60)
@given(st.floats(-3, 3), small, small)
def test_triad_recovers_attitude(phi, theta, psi):
    r = rot_ic_body(phi, theta, psi)
    g, m = np.array([1.0, 0, 0]), np.array([0.3, 0.1, -0.9])
    r_est = triad(r.T @ g, r.T @ m, g, m)
    np.testing.assert_allclose(r_est, r, atol=1e-9)
    e = euler_from_rotation(r)
    np.testing.assert_allclose(rot_ic_body(*e), r, atol=1e-9)


def test_physical_imu_noise_free_reads_the_truth():
    imu = IMU(NoiseConfig(imu_mode="physical"), np.random.default_rng(0))
    ph, th, ps, acc, mag, gyro = imu.read(0.4, 0.1, -0.2, np.zeros(3))
    assert np.allclose([ph, th, ps], [0.4, 0.1, -0.2], atol=1e-9)
    assert math.isclose(np.linalg.norm(acc), 1.0)


def test_same_seed_same_readings_other_seed_other_readings():
    cfg = NoiseConfig(acc_noise=0.01, mag_noise=0.01, acc_bias=0.05, mag_bias=0.05)
    a = [IMU(cfg, np.random.default_rng(7)).read(0.1, 0.0, 0.0, np.zeros(3))[:3] for _ in range(2)]
    b = IMU(cfg, np.random.default_rng(8)).read(0.1, 0.0, 0.0, np.zeros(3))[:3]
    assert a[0] == a[1]
    assert a[0] != b


def test_load_cell_scale():
    assert load_cell_volts(2500.0) == 10.0 and load_cell_volts(-1250.0) == -5.0


def test_thesis_imu_fast_and_pure_read_the_same_numbers():
    if not jit_available():
        pytest.skip("the compiled path needs numba (extra 'fast') and DRILLTWIN_JIT not 0")
    cfg = NoiseConfig(acc_noise=0.01, mag_noise=0.02, acc_bias=0.05, mag_bias=0.05)
    fast, pure = (IMU(cfg, np.random.default_rng(3), fast=f) for f in (True, False))
    assert (fast.kernel, pure.kernel) == ("numba", "python")
    attitudes = np.random.default_rng(4).uniform(-1.0, 1.0, (5000, 3)).tolist()
    got = [(fast.read(*a, None)[:3], pure.read(*a, None)[:3]) for a in attitudes]
    assert all(f == p for f, p in got)  # bit for bit, across block refills of the draws
    assert len({f for f, _ in got}) == len(got)


def test_thesis_imu_reading_equals_the_gravity_tilt_expression():
    cfg = NoiseConfig(acc_noise=0.0, mag_noise=0.0, acc_bias=0.05, mag_bias=0.03)
    imu = IMU(cfg, np.random.default_rng(5), fast=False)
    ph, th, ps = imu.read(0.3, 0.2, -0.1, None)[:3]
    assert (th, ps) == gravity_tilt_angles(0.3, 0.2, -0.1, imu.acc_bias.tolist())
    assert ph == 0.3 + float(imu.mag_bias[0])
