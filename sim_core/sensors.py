"""Sensors of the rig (SPEC §4; thesis §2.7, §6.1.2, §7.4.2–7.4.3).

Measured: hoisting-motor speed and position (encoder), top-drive speed and position, top-drive
torque, WOB (load cell, ±10 V ↔ ±2500 N, thesis eq. 4.1) and the downhole IMU (ICM-20948).

IMU modes
- "thesis" (reproduces the thesis): the gravity direction in the body frame plus bias and noise
  gives pitch θ and yaw ψ (`gravity_tilt_angles`); roll φ is the true roll plus a magnetometer
  bias and noise.
- "physical": per-axis biases and white noise on the accelerometer (g units), magnetometer
  (Earth field with dip, unit total field) and gyro (rad/s) vectors in the body frame; attitude
  recovered as MWD tools do it, by TRIAD with gravity as the primary vector.

In {Ic} gravity points along +x_c (straight down). Every noise source draws from the
`numpy.random.Generator` it is given (seeded from the scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.backend import MATH
from sim_core.config import NoiseConfig
from sim_core.frames import cross, inertial_to_control, norm, rot_ic_body
from sim_core.imu_reading import thesis_reading, tilt_angles, tilt_vector
from sim_core.kernels import imu_kernel
from sim_core.normal_draws import NormalDraws

LOAD_CELL_FULL_SCALE_N = 2500.0  # ±10 V ↔ ±2500 N
LOAD_CELL_FULL_SCALE_V = 10.0


def load_cell_volts(wob_n: float) -> float:
    """Load-cell voltage for a force (thesis eq. 4.1, linear, ±10 V ↔ ±2500 N)."""
    return wob_n * LOAD_CELL_FULL_SCALE_V / LOAD_CELL_FULL_SCALE_N


def gravity_tilt_angles(phi, theta, psi, bias_xyz, ops=MATH):
    """Thesis-mode IMU: (θ_m, ψ_m) from the body-frame gravity direction plus a bias.

    g_b = R_Ic_bodyᵀ·e1 (gravity along +x_c); with a = g_b + b and v = Rx(φ)·a,
    θ_m = atan2(v_z, v_x) and ψ_m = −asin(v_y/|v|) (since Rx(φ)·g_b = (cθcψ, −sψ, sθcψ)).
    `bias_xyz` is a 3-sequence (bias plus noise, g units). Written for math or CasADi (`ops`),
    so the EKF's measurement function is this same expression (`imu_reading.tilt_vector`).
    """
    if ops is MATH:
        return tilt_angles(phi, theta, psi, bias_xyz[0], bias_xyz[1], bias_xyz[2])
    import casadi as ca

    vx, vy, vz = tilt_vector(
        ops.sin(phi),
        ops.cos(phi),
        ops.sin(theta),
        ops.cos(theta),
        ops.sin(psi),
        ops.cos(psi),
        bias_xyz[0],
        bias_xyz[1],
        bias_xyz[2],
    )
    return ca.atan2(vz, vx), -ca.asin(vy / ops.sqrt(vx * vx + vy * vy + vz * vz))


def euler_from_rotation(r: np.ndarray) -> tuple[float, float, float]:
    """(φ, θ, ψ) of R = Rz(ψ)·Ry(θ)·Rx(φ)."""
    theta = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    psi = math.atan2(r[1, 0], r[0, 0])
    phi = math.atan2(r[2, 1], r[2, 2])
    return phi, theta, psi


def triad(v1_b, v2_b, v1_ref, v2_ref) -> np.ndarray:
    """TRIAD attitude: the rotation R (body → reference) from two vector pairs, v1 primary."""

    def frame(a, b):
        t1 = a / norm(a)
        t2 = cross(a, b)
        t2 /= norm(t2)
        return np.column_stack([t1, t2, cross(t1, t2)])

    return frame(v1_ref, v2_ref) @ frame(v1_b, v2_b).T


def magnetic_reference_c(dip_deg: float, declination_deg: float) -> np.ndarray:
    """The Earth field's direction in {Ic} (unit vector) from its dip and declination, deg."""
    dip, dec = math.radians(dip_deg), math.radians(declination_deg)
    m_i = np.array([math.cos(dip) * math.cos(dec), math.cos(dip) * math.sin(dec), math.sin(dip)])
    return inertial_to_control(m_i)


GRAVITY_REF_C = np.array([1.0, 0.0, 0.0])  # gravity in {Ic}: straight down, along +x_c


def attitude_from_vectors(
    acc_b: np.ndarray, mag_b: np.ndarray, mag_ref_c: np.ndarray
) -> tuple[float, float, float]:
    """(φ, θ, ψ) of the body in {Ic}, rad, from the accelerometer (g) and magnetometer (any
    unit) vectors in the body frame, as MWD tools do it: TRIAD, gravity the primary vector."""
    return euler_from_rotation(triad(acc_b, mag_b, GRAVITY_REF_C, mag_ref_c))


def vectors_from_attitude(
    phi: float, theta: float, psi: float, mag_ref_c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The noise-free accelerometer (g) and magnetometer (unit field) vectors in the body frame
    of a body at (φ, θ, ψ) in {Ic}, rad (the inverse of `attitude_from_vectors`)."""
    r = rot_ic_body(phi, theta, psi)
    return r.T @ GRAVITY_REF_C, r.T @ mag_ref_c


@dataclass
class Measurement:
    """One sample of every sensor. Angles in rad, speeds in RPM, SI otherwise."""

    t_s: float
    hm_pos_m: float  # hoisting-motor position, positive down (encoder)
    hm_rpm: float
    td_rpm: float
    td_angle_rad: float  # top-drive position (encoder), unwrapped
    td_torque_nm: float
    wob_n: float  # load cell
    imu_phi: float  # roll / tool face, rad
    imu_theta: float
    imu_psi: float
    acc_b: np.ndarray | None = None  # physical mode raw vectors, body frame
    mag_b: np.ndarray | None = None
    gyro_b: np.ndarray | None = None
    # what a connected rig reports acting on (its set-points); None where it reports none
    sp_td_rpm: float | None = None  # top-drive speed set-point, RPM
    sp_hm_rpm: float | None = None  # hoisting-motor speed set-point, RPM (block velocity / k_hm)


class IMU:
    """Downhole IMU in either mode; biases drawn once at construction from `rng`."""

    def __init__(self, cfg: NoiseConfig, rng: np.random.Generator, fast: bool = True):
        self.cfg = cfg
        self.rng = rng
        signs = rng.choice([-1.0, 1.0], size=9) if cfg.random_bias_direction else np.ones(9)
        self.acc_bias = cfg.acc_bias * signs[0:3]
        self.mag_bias = cfg.mag_bias * signs[3:6]
        self.gyro_bias = cfg.gyro_bias_rad_s * signs[6:9]
        self.mag_ref_c = magnetic_reference_c(cfg.magnetic_dip_deg, cfg.magnetic_declination_deg)
        self.grav_ref_c = GRAVITY_REF_C
        self._last_phi = 0.0
        # thesis mode: one call of `imu_reading.thesis_reading`, compiled by numba (arrays in)
        # or plain Python (floats in: scalar math beats numpy on three numbers)
        kern = imu_kernel() if fast and cfg.imu_mode == "thesis" else None
        self._thesis = thesis_reading if kern is None else kern
        self.kernel = "python" if kern is None else "numba"  # the thesis mode's reading
        self._acc_bias = (
            [float(b) for b in self.acc_bias] if kern is None else np.array(self.acc_bias, float)
        )
        self._roll_bias = float(self.mag_bias[0])
        self._acc_noise, self._mag_noise = float(cfg.acc_noise), float(cfg.mag_noise)
        self._n_draws = 3 * (cfg.acc_noise > 0) + (cfg.mag_noise > 0)
        self._draws = NormalDraws(rng)  # thesis mode's noise, after the biases' draws
        # thesis mode: its draws as the kernel takes them (an array, or floats); None otherwise
        self._take = None
        if cfg.imu_mode == "thesis":
            d = self._draws
            self._take = d.ahead if self.kernel == "numba" else d.ahead_floats

    def read(self, phi: float, theta: float, psi: float, omega_b: np.ndarray | None):
        """Angles (φ, θ, ψ) measured, and the raw vectors (None in thesis mode). `omega_b`
        (body rates, rad/s) is read by the physical mode's gyro only."""
        if self._take is not None:  # thesis mode
            draws = self._draws
            z, k = self._take(self._n_draws)
            ph, th, ps, k = self._thesis(
                phi,
                theta,
                psi,
                self._acc_bias,
                self._roll_bias,
                self._acc_noise,
                self._mag_noise,
                z,
                k,
            )
            draws.advance(k)
            return ph, th, ps, None, None, None
        c = self.cfg
        rng = self.rng
        r = rot_ic_body(phi, theta, psi)
        acc = r.T @ self.grav_ref_c + self.acc_bias + rng.normal(0.0, c.acc_noise or 0.0, 3)
        mag = r.T @ self.mag_ref_c + self.mag_bias + rng.normal(0.0, c.mag_noise or 0.0, 3)
        gyro = omega_b + self.gyro_bias + rng.normal(0.0, c.gyro_noise_rad_s or 0.0, 3)
        ph, th, ps = attitude_from_vectors(acc, mag, self.mag_ref_c)
        # keep the roll continuous: unwrap it next to the previous reading
        ph = ph + 2.0 * math.pi * round((self._last_phi - ph) / (2.0 * math.pi))
        self._last_phi = ph
        return ph, th, ps, acc, mag, gyro
