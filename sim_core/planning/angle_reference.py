"""Tool-face (roll) reference from the reference point (thesis §6.4.4, eqs. 6.31–6.36; SPEC §6).

The thesis takes e = reference − bit in {Ic}, keeps its y, z parts (the plane across a vertical
hole) and sets φ_r = −atan2(−e_y, −e_z) (eq. 6.34), then unwraps it to the 2πn nearest the current
φ (eqs. 6.35–6.36). Generalised to any attitude: keep the part of e across the BHA axis and roll the
bend towards it (`frames.roll_for_bend_direction`); near vertical both agree.
"""

from __future__ import annotations

import math

import numpy as np

from sim_core.frames import body_axis_ic, norm, roll_for_bend_direction, unwrap_near

#: |e⊥| (m) below which there is no direction to steer to and φ is kept.
E_PERP_EPS_M = 1e-12


def tool_face_reference(
    phi_now: float, theta: float, psi: float, bit_c: np.ndarray, ref_c: np.ndarray
) -> float:
    """Tool-face reference φ_r (rad), unwrapped to the 2πn nearest `phi_now`.

    phi_now, theta, psi: current roll, pitch, yaw (rad) of the BHA in {Ic}.
    bit_c, ref_c: bit position and reference point in {Ic} (m).
    Returns phi_now when the error has no part across the BHA axis (eq. 6.34, first case).
    """
    e = np.subtract(ref_c, bit_c, dtype=float).reshape(3)
    axis = np.array(body_axis_ic(theta, psi), dtype=float)
    e_perp = e - float(e.dot(axis)) * axis  # .dot: `@`'s number (numpy's one dot) at less cost
    if norm(e_perp) <= E_PERP_EPS_M:
        return float(phi_now)
    phi_r = roll_for_bend_direction(theta, psi, e_perp)
    if not math.isfinite(phi_r):
        return float(phi_now)
    return float(unwrap_near(phi_r, float(phi_now)))
