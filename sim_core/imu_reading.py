"""The thesis-mode IMU's reading as functions over numbers (SPEC §4; thesis §6.1.2, §7.4.3).

`tilt_vector` is the gravity direction of the body at (φ, θ, ψ) in {Ic} plus the accelerometer
bias, turned back by the roll: the arithmetic of `sensors.gravity_tilt_angles`, which serves
math and CasADi alike (it only adds and multiplies the sines and cosines it is given).
`tilt_angles` is that expression over floats and `thesis_reading` one whole reading with its
noise, both plain Python that numba compiles unchanged (`kernels.imu_kernel`), so the simulated
IMU's fast and pure paths are the same function. Angles in rad, accelerations in g.
"""

from __future__ import annotations

import math


def tilt_vector(sf, cf, st, ct, sp, cp, bx, by, bz):
    """v = Rx(φ)·(g_b + b), g_b = R_Ic_bodyᵀ·e1 (gravity along +x_c), from the sines and
    cosines of φ, θ, ψ and the bias (g units); floats or CasADi symbols."""
    # g_b = Rᵀe1 = first row of R = (cψcθ, cψsθsφ − sψcφ, cψsθcφ + sψsφ)
    gx = cp * ct + bx
    gy = cp * st * sf - sp * cf + by
    gz = cp * st * cf + sp * sf + bz
    return gx, cf * gy - sf * gz, sf * gy + cf * gz


def tilt_angles(phi: float, theta: float, psi: float, bx: float, by: float, bz: float):
    """(θ_m, ψ_m) = (atan2(v_z, v_x), −asin(v_y/|v|)) of `tilt_vector`, rad, over floats."""
    vx, vy, vz = tilt_vector(
        math.sin(phi),
        math.cos(phi),
        math.sin(theta),
        math.cos(theta),
        math.sin(psi),
        math.cos(psi),
        bx,
        by,
        bz,
    )
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    return math.atan2(vz, vx), -math.asin(max(-1.0, min(1.0, vy / norm)))


def thesis_reading(phi, theta, psi, acc_bias, roll_bias, acc_noise, mag_noise, normals, k):
    """One thesis-mode reading (φ_m, θ_m, ψ_m, rad) of the true attitude (φ, θ, ψ) in {Ic}, and
    the index of the next unused standard normal in `normals` (from index `k` on: the
    accelerometer's three, then the roll's, where their σ is > 0).

    The accelerometer reads gravity plus `acc_bias` (3, g) plus N(0, acc_noise²) a component;
    the roll is the true roll plus the magnetometer's `roll_bias` plus N(0, mag_noise²) (rad).
    normal(0, σ) is taken as 0 + σ·z of the standard normal z, as numpy draws it.
    """
    bx, by, bz = acc_bias[0], acc_bias[1], acc_bias[2]
    if acc_noise > 0:
        bx = bx + (0.0 + acc_noise * normals[k])
        by = by + (0.0 + acc_noise * normals[k + 1])
        bz = bz + (0.0 + acc_noise * normals[k + 2])
        k += 3
    th, ps = tilt_angles(phi, theta, psi, bx, by, bz)
    ph = phi + roll_bias
    if mag_noise > 0:
        ph += 0.0 + mag_noise * normals[k]
        k += 1
    return ph, th, ps, k
