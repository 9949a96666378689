"""Frames, rotations and drilling angles.

Frames (SPEC §1, thesis §6.1.4):
- {I}: inertial, origin where the bit first tags the rock; x north, y east, z down (m).
- {Ic}: control frame, {I} turned −90° about y: p_Ic = (z, y, −x) of p_I. The hole starts along
  +x_c, so the Euler pitch stays far from ±90° in a vertical hole.
- body: the BHA, x along the BHA towards the bit; R_Ic_body = Rz(ψ)·Ry(θ)·Rx(φ) (thesis eq. 6.4).
- The bent sub turns the bit by α about body y: bit direction = R_Ic_body·Ry(α)·[1, 0, 0].

Every rotation here is written once, expanded, against a math back end (see `backend.py`) so the
model can use the same expressions for floats, numpy batches and CasADi symbols.

Drilling terms: inclination = angle of the hole tangent from vertical (z down in {I}); azimuth =
angle from north, clockwise seen from above (towards east), in [0, 2π); tool face φ = the roll
of the bend: near vertical φ = 0 points the bend north, φ = π/2 east.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from sim_core.backend import MATH

TWO_PI = 2.0 * math.pi
BEND_BODY = np.array([0.0, 0.0, -1.0])  # the bend in the body frame: R·Ry(α)·x bends to −z


# ----------------------------------------------------------------------------- {I} ↔ {Ic}
def inertial_to_control(p_i: np.ndarray) -> np.ndarray:
    """Point(s) in {I} (…, 3) → {Ic}: (x, y, z) ↦ (z, y, −x)."""
    p = np.asarray(p_i, dtype=float)
    if p.ndim == 1:
        return np.array([p[2], p[1], -p[0]])
    return np.stack([p[..., 2], p[..., 1], -p[..., 0]], axis=-1)


def control_to_inertial(p_c: np.ndarray) -> np.ndarray:
    """Point(s) in {Ic} (…, 3) → {I}: (x_c, y_c, z_c) ↦ (−z_c, y_c, x_c)."""
    p = np.asarray(p_c, dtype=float)
    if p.ndim == 1:
        return np.array([-p[2], p[1], p[0]])
    return np.stack([-p[..., 2], p[..., 1], p[..., 0]], axis=-1)


def control_to_inertial_xyz(x_c: float, y_c: float, z_c: float) -> tuple[float, float, float]:
    """`control_to_inertial` of one point as three floats (for scalar math in the loop)."""
    return (-z_c, y_c, x_c)


# ----------------------------------------------------------------------------- rotations
def bit_direction_ic(phi, theta, psi, alpha, ops: SimpleNamespace = MATH):
    """Unit bit direction in {Ic}: Rz(ψ)·Ry(θ)·Rx(φ)·Ry(α)·e1 (thesis eq. 6.16, 6.20–6.22).

    Returns a tuple (dx, dy, dz) of expressions of the back end `ops`.
    """
    sa, ca_ = ops.sin(alpha), ops.cos(alpha)
    sf, cf = ops.sin(phi), ops.cos(phi)
    st, ct = ops.sin(theta), ops.cos(theta)
    sp, cp = ops.sin(psi), ops.cos(psi)
    # Rx(φ)·Ry(α)·e1 = (cα, sφ·sα, −cφ·sα)
    a, b, c = ca_, sf * sa, -cf * sa
    # Ry(θ)
    a1 = ct * a + st * c
    c1 = -st * a + ct * c
    # Rz(ψ)
    return (cp * a1 - sp * b, sp * a1 + cp * b, c1)


def body_axis_ic(theta, psi, ops: SimpleNamespace = MATH):
    """BHA axis (body x) in {Ic}: R_Ic_body·e1 = (cψ·cθ, sψ·cθ, −sθ); independent of roll."""
    ct = ops.cos(theta)
    return (ops.cos(psi) * ct, ops.sin(psi) * ct, -ops.sin(theta))


def euler_rates(phi, theta, p, q, r, ops: SimpleNamespace = MATH):
    """Euler-angle rates from body rates: [φ̇, θ̇, ψ̇] = E(φ, θ)·[p, q, r] (thesis eq. 6.13–6.14).

    E = (1/cos θ)·[[cos θ, sin φ sin θ, cos φ sin θ],
                   [0,     cos φ cos θ, −sin φ cos θ],
                   [0,     sin φ,        cos φ      ]]
    (The thesis's eq. 6.23 drops a 1/cos θ; this is the correct form.)
    """
    sf, cf = ops.sin(phi), ops.cos(phi)
    tt = ops.tan(theta)
    ct = ops.cos(theta)
    phi_dot = p + (sf * q + cf * r) * tt
    theta_dot = cf * q - sf * r
    psi_dot = (sf * q + cf * r) / ct
    return (phi_dot, theta_dot, psi_dot)


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by a (rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by a (rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by a (rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_ic_body(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_Ic_body = Rz(ψ)·Ry(θ)·Rx(φ), body → {Ic} (for display and sensors, not the hot loop)."""
    return rot_z(psi) @ rot_y(theta) @ rot_x(phi)


# Fixed rotation {Ic} → {I}: p_I = R_I_IC · p_Ic.
R_I_IC = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def rot_i_body(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body → {I} rotation matrix (for the 3-D scene)."""
    return R_I_IC @ rot_ic_body(phi, theta, psi)


def norm(v: np.ndarray) -> float:
    """Length of a vector (1-D array): `np.linalg.norm`'s number (it is √(v·v) too) without
    its overhead, for the loop. `v.dot(v)` is `v @ v`'s number (both are numpy's DOUBLE_dot,
    BLAS's ddot) at two thirds of its cost."""
    return math.sqrt(float(v.dot(v)))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors: `np.cross`'s number (the same products, then the same
    differences: a₁b₂ − a₂b₁, a₂b₀ − a₀b₂, a₀b₁ − a₁b₀) without the cost of its general
    version (~85 µs a call on a slow machine, against ~3)."""
    a0, a1, a2 = np.asarray(a, dtype=float).tolist()
    b0, b1, b2 = np.asarray(b, dtype=float).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


# ----------------------------------------------------------------------------- angles
def wrap_to_pi(a):
    """Wrap angle(s) to [−π, π), rad: a float for a float (Python's % and numpy's give the same
    number; the loop's scalars skip numpy's overhead), an array for anything else."""
    if isinstance(a, float):
        return (a + math.pi) % TWO_PI - math.pi
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


def unwrap_near(angle: float, reference: float) -> float:
    """angle + 2πn with the integer n that brings it nearest to `reference` (thesis eq. 6.35–6.36)."""
    return angle + TWO_PI * round((reference - angle) / TWO_PI)


def inclination_azimuth(t_i: np.ndarray) -> tuple[float, float]:
    """Hole tangent in {I} → (inclination, azimuth) in rad; azimuth in [0, 2π), 0 when vertical."""
    t = np.asarray(t_i, dtype=float)
    n = norm(t)
    tx, ty, tz = t.tolist()
    tz = max(-1.0, min(1.0, tz / n))
    inc = math.acos(tz)
    az = math.atan2(ty, tx) % TWO_PI if math.hypot(tx, ty) > 1e-12 * n else 0.0
    return inc, az


def tangent_from_inclination_azimuth(inc: float, az: float) -> np.ndarray:
    """(inclination, azimuth) in rad → unit tangent in {I}."""
    s = math.sin(inc)
    return np.array([s * math.cos(az), s * math.sin(az), math.cos(inc)])


def bit_direction_i(phi: float, theta: float, psi: float, alpha: float) -> np.ndarray:
    """Unit bit (hole) direction in {I}."""
    return np.array(bit_direction_i_xyz(phi, theta, psi, alpha))


def bit_direction_i_xyz(
    phi: float, theta: float, psi: float, alpha: float
) -> tuple[float, float, float]:
    """`bit_direction_i` as three floats (for scalar math in the loop)."""
    d = bit_direction_ic(phi, theta, psi, alpha)
    return (-d[2], d[1], d[0])


def body_axis_i(theta: float, psi: float) -> np.ndarray:
    """BHA axis in {I}."""
    d = body_axis_ic(theta, psi)
    return np.array([-d[2], d[1], d[0]])


def _rz_ry(theta: float, psi: float) -> np.ndarray:
    """Rz(ψ)·Ry(θ) written out: `rot_z(psi) @ rot_y(theta)` to the bit (each entry is one
    product or copy, the other terms of its sum exact zeros; `+ 0.0` turns a −0.0 into the
    +0.0 that such a sum gives)."""
    c, s = math.cos(psi), math.sin(psi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array(
        [
            [c * ct, -s + 0.0, c * st + 0.0],
            [s * ct + 0.0, c, s * st + 0.0],
            [-st + 0.0, 0.0, ct],
        ]
    )


def roll_for_bend_direction(theta: float, psi: float, n_c: np.ndarray) -> float:
    """Roll φ (rad, in (−π, π]) that points the bend towards direction `n_c` given in {Ic}.

    The bend at roll φ points along R0·(0, sin φ, −cos φ) with R0 = Rz(ψ)·Ry(θ); so with
    (a, b) the body y, z components of R0ᵀ·n_c, φ = atan2(a, −b). Near vertical this is the
    thesis's φ_r = −atan2(−e_y, −e_z) (eq. 6.34). Returns nan when n_c is along the BHA axis.
    """
    v = _rz_ry(theta, psi).T @ np.asarray(n_c, dtype=float)
    a, b = v[1], v[2]
    if math.hypot(a, b) < 1e-15:
        return float("nan")
    return math.atan2(a, -b)
