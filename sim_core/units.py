"""Unit conversions used at the edges (SI inside; RPM for motor speeds as on the rig)."""

from __future__ import annotations

import math

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
INCH_M = 0.0254
BAR_PA = 1e5  # pressure: 1 bar in Pa


M_S_TO_CM_MIN = 6000.0  # ROP: m/s → cm/min (the rig's 0.67 cm/min is 1.117e-4 m/s)


def m_s_to_cm_min(v_m_s: float) -> float:
    """Speed m/s → cm/min (how ROP is quoted on the rig)."""
    return v_m_s * M_S_TO_CM_MIN
