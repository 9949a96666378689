"""The rig's signals: D-WIS-style names, SI units, WITS0 codes and plausible ranges, held once.

A connected rig reports surface and downhole signals (what an EDR and a directional tool give),
not the twin's sensor record (hoisting-encoder position, IMU Euler angles in {Ic}); the
conversion between the two lives in `mapping.py`. Names follow the D-WIS vocabulary where it has
one (WOB, SurfaceRPM, SurfaceTorque, BitDepth, HoleDepth, HookPosition, InstantaneousROP,
HookLoad, SurfaceRPMSetPoint, TopOfStringVelocitySetPoint); the downhole tool's angles are
Inclination, Azimuth, ToolFace (gravity) and MagneticToolFace — or, from a tool that reports
its raw sensors instead (`RigMapping.attitude: raw`), AccelerometerX/Y/Z and MagnetometerX/Y/Z
in the tool's body frame.

Inside the links every value is SI (m, m/s, N, N·m, rad, T; rotary speed in RPM and
acceleration in g, as in the twin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    name: str  # D-WIS-style name, also the OPC UA browse name looked for by default
    si_unit: str  # unit inside the twin (a DIMENSION of sim_core.units)
    wire_unit: str  # default unit on the wire (WITS0; OPC UA nodes without EngineeringUnits)
    wits: str | None  # WITS0 record+item code
    lo: float  # plausible range in SI: a value outside is rejected
    hi: float
    meaning: str
    setpoint: bool = False  # written to the rig (only with control enabled)


TWO_PI = 2.0 * math.pi
SIGNALS: dict[str, Signal] = {
    s.name: s
    for s in (
        Signal("BitDepth", "m", "m", "0108", -100.0, 20000.0, "bit measured depth from the datum"),
        Signal(
            "HoleDepth", "m", "m", "0110", -100.0, 20000.0, "hole measured depth from the datum"
        ),
        Signal("HookPosition", "m", "m", "0112", -100.0, 100.0, "block position, up positive"),
        Signal("InstantaneousROP", "m/s", "m/h", "0113", -1.0, 1.0, "rate of penetration"),
        Signal("HookLoad", "N", "kN", "0114", -1e7, 1e7, "hook load"),
        Signal("WOB", "N", "kN", "0116", -1e6, 1e6, "weight on bit"),
        Signal("SurfaceTorque", "N.m", "kN.m", "0118", -1e5, 1e5, "top-drive torque"),
        Signal("SurfaceRPM", "rpm", "rpm", "0120", -1000.0, 1000.0, "top-drive speed"),
        Signal("Inclination", "rad", "deg", "0713", 0.0, math.pi, "tool axis from vertical"),
        Signal("Azimuth", "rad", "deg", "0715", -TWO_PI, TWO_PI, "tool axis from north, clockwise"),
        Signal("MagneticToolFace", "rad", "deg", "0716", -TWO_PI, TWO_PI, "bend from north side"),
        Signal("ToolFace", "rad", "deg", "0717", -TWO_PI, TWO_PI, "bend from high side (gravity)"),
        *(
            Signal(f"Accelerometer{a}", "g", "g", None, -20.0, 20.0, f"tool body {a}, gravity")
            for a in "XYZ"
        ),
        *(
            Signal(f"Magnetometer{a}", "T", "nT", None, -1e-3, 1e-3, f"tool body {a}, Earth field")
            for a in "XYZ"
        ),
        Signal(
            "SurfaceRPMSetPoint",
            "rpm",
            "rpm",
            None,
            -1000.0,
            1000.0,
            "top-drive speed set-point",
            setpoint=True,
        ),
        Signal(
            "TopOfStringVelocitySetPoint",
            "m/s",
            "m/s",
            None,
            -1.0,
            1.0,
            "block velocity set-point, down positive",
            setpoint=True,
        ),
    )
}
MEASURED = tuple(n for n, s in SIGNALS.items() if not s.setpoint)
SETPOINTS = tuple(n for n, s in SIGNALS.items() if s.setpoint)
# What a rig must give for the twin to run on it (one of the depth sources and a tool face
# are checked separately in mapping.RigMapping).
REQUIRED = ("BitDepth", "WOB", "SurfaceRPM", "SurfaceTorque", "Inclination", "Azimuth")
ANGLES = ("Inclination", "Azimuth", "ToolFace", "MagneticToolFace")  # a tool's computed attitude
ACCELEROMETER = ("AccelerometerX", "AccelerometerY", "AccelerometerZ")
MAGNETOMETER = ("MagnetometerX", "MagnetometerY", "MagnetometerZ")
RAW_IMU = ACCELEROMETER + MAGNETOMETER  # a tool's raw sensors, body frame
WITS_DATE = ("0105", "0705")  # YYMMDD (or YYYYMMDD)
WITS_TIME = ("0106", "0706")  # HHMMSS, optionally with a fraction of a second

# Unit spellings seen in OPC UA EngineeringUnits and EDR configurations → sim_core.units names.
UNIT_ALIASES = {
    "kNm": "kN.m",
    "kN m": "kN.m",
    "kN*m": "kN.m",
    "Nm": "N.m",
    "N m": "N.m",
    "m/hr": "m/h",
    "RPM": "rpm",
    "r/min": "rpm",
    "degree": "deg",
    "degrees": "deg",
    "dega": "deg",
    "radian": "rad",
    "kdaN": "kDN",
}


def canonical_unit(unit: str) -> str:
    """A unit as spelled on the wire → its sim_core.units name."""
    u = unit.strip()
    return UNIT_ALIASES.get(u, u)
