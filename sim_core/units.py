"""Unit conversions used at the edges (SI inside; RPM for motor speeds as on the rig)."""

from __future__ import annotations

import math

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
INCH_M = 0.0254
BAR_PA = 1e5  # pressure: 1 bar in Pa
G0_M_S2 = 9.80665  # standard gravity, m/s² (an accelerometer reads in g)


M_S_TO_CM_MIN = 6000.0  # ROP: m/s → cm/min (the rig's 0.67 cm/min is 1.117e-4 m/s)


def m_s_to_cm_min(v_m_s: float) -> float:
    """Speed m/s → cm/min (how ROP is quoted on the rig)."""
    return v_m_s * M_S_TO_CM_MIN


# Units seen at the rig links (WITS0, OPC UA engineering units, mapping files): the factor that
# turns a value in that unit into SI (m, s, N, N·m, rad; motor speeds stay in RPM). One table,
# so every edge converts the same way. Names are case-sensitive as written on the wire.
M_PER_FT = 0.3048
N_PER_LBF = 4.4482216152605
TO_SI: dict[str, float] = {
    # length
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "ft": M_PER_FT,
    # speed (ROP, block velocity)
    "m/s": 1.0,
    "m/h": 1.0 / 3600.0,
    "m/min": 1.0 / 60.0,
    "cm/min": 1.0 / M_S_TO_CM_MIN,
    "ft/h": M_PER_FT / 3600.0,
    # force
    "N": 1.0,
    "daN": 10.0,
    "kN": 1000.0,
    "kDN": 10000.0,  # kilo-decanewton, as some EDRs log WOB and hookload
    "lbf": N_PER_LBF,
    "klbf": 1000.0 * N_PER_LBF,
    # torque
    "N.m": 1.0,
    "N·m": 1.0,
    "kN.m": 1000.0,
    "kN·m": 1000.0,
    "ft.lbf": M_PER_FT * N_PER_LBF,
    "kft.lbf": 1000.0 * M_PER_FT * N_PER_LBF,
    # angle
    "rad": 1.0,
    "deg": math.pi / 180.0,
    "°": math.pi / 180.0,
    # rotary speed (kept in RPM inside)
    "rpm": 1.0,
    "rev/min": 1.0,
    "1/min": 1.0,
    # acceleration (a downhole accelerometer; kept in g inside, as the IMU reads it)
    "g": 1.0,
    "m/s2": 1.0 / G0_M_S2,
    "m/s²": 1.0 / G0_M_S2,
    # magnetic flux density (a downhole magnetometer)
    "T": 1.0,
    "mT": 1e-3,
    "uT": 1e-6,
    "µT": 1e-6,
    "nT": 1e-9,
    "G": 1e-4,
    "mG": 1e-7,
}
# The SI unit each of the above belongs to (its dimension), to tell a WOB in kN from one in °C.
DIMENSION: dict[str, str] = {
    **dict.fromkeys(["m", "cm", "mm", "ft"], "m"),
    **dict.fromkeys(["m/s", "m/h", "m/min", "cm/min", "ft/h"], "m/s"),
    **dict.fromkeys(["N", "daN", "kN", "kDN", "lbf", "klbf"], "N"),
    **dict.fromkeys(["N.m", "N·m", "kN.m", "kN·m", "ft.lbf", "kft.lbf"], "N.m"),
    **dict.fromkeys(["rad", "deg", "°"], "rad"),
    **dict.fromkeys(["rpm", "rev/min", "1/min"], "rpm"),
    **dict.fromkeys(["g", "m/s2", "m/s²"], "g"),
    **dict.fromkeys(["T", "mT", "uT", "µT", "nT", "G", "mG"], "T"),
}


def to_si(value: float, unit: str) -> float:
    """A value in `unit` (a key of TO_SI) → SI; KeyError names an unknown unit."""
    return value * TO_SI[unit]


def from_si(value: float, unit: str) -> float:
    """An SI value → `unit` (a key of TO_SI)."""
    return value / TO_SI[unit]


def same_dimension(unit: str, si_unit: str) -> bool:
    """Whether `unit` converts to `si_unit` (e.g. "kN" to "N"); False for unknown units."""
    return DIMENSION.get(unit) == si_unit
