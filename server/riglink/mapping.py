"""Rig signals ↔ the twin's Measurement, and the user's mapping file.

A rig reports what an EDR and a directional tool give; the twin's sensor record is the simulated
rig's. The conversion, written once (rotations through sim_core.frames, units through
sim_core.units):

| twin (Measurement) | from the rig | how |
|---|---|---|
| `hm_pos_m` (string position, MD below the tag point, down +) | HookPosition, else BitDepth | `block_position_at_tag_m − HookPosition`; else `BitDepth − depth_datum_m + max(0, WOB)/K_wc` (the bit sits above the string's end by the load cell's compression) |
| `hm_rpm` | successive positions | Δ`hm_pos_m`/Δt / k_hm |
| `td_rpm` | SurfaceRPM | as is |
| `td_angle_rad` | SurfaceRPM | integrated over time |
| `td_torque_nm` | SurfaceTorque | kN·m → N·m |
| `wob_n` | WOB | kN → N |
| `imu_phi, imu_theta, imu_psi` (body in {Ic}) | Inclination, Azimuth, ToolFace / MagneticToolFace | `attitude_from_tool_face`: θ, ψ from the tool axis, φ from the bend's tool face (magnetic below `magnetic_below_inc_rad`, gravity above), unwrapped next to the roll the top drive predicts |
| `imu_phi, imu_theta, imu_psi`, `acc_b`, `mag_b` (`attitude: raw`) | AccelerometerX/Y/Z (g), MagnetometerX/Y/Z (T) | `sensors.attitude_from_vectors` (TRIAD, gravity first, the scenario's magnetic dip and declination), as the simulated IMU does it; φ unwrapped next to the top drive's prediction; `acc_b` in g and `mag_b` scaled to a unit field, as the twin's IMU gives them |

The emulator goes the other way (`SignalEncoder`, with `tool_faces`): BitDepth from the
encoder less the compression, HoleDepth the deepest bit so far, InstantaneousROP the hole
depth's rate over the last second, HookLoad = string weight − WOB. A link's samples are
`RigMeasurement`s: the Measurement plus the sample's rig time (`utc_s`) and every rig value (`rig`,
SI by D-WIS name).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from server.riglink.signals import (
    ACCELEROMETER,
    ANGLES,
    MAGNETOMETER,
    RAW_IMU,
    REQUIRED,
    SIGNALS,
    canonical_unit,
)
from sim_core.frames import (
    BEND_BODY,
    inclination_azimuth,
    inertial_to_control,
    roll_for_bend_direction,
    rot_i_body,
    tangent_from_inclination_azimuth,
    unwrap_near,
)
from sim_core.guidance import bend_direction_from_tool_face, tool_face_gravity, tool_face_magnetic
from sim_core.sensors import Measurement, attitude_from_vectors, vectors_from_attitude
from sim_core.units import RPM_TO_RAD_S, TO_SI, same_dimension


@dataclass
class RigMeasurement(Measurement):
    """A Measurement received from a connected rig."""

    utc_s: float = math.nan  # the rig's clock at the sample, UNIX seconds
    rig: dict = field(default_factory=dict)  # the rig's own signals by D-WIS name, SI


class MappingError(ValueError):
    """The rig cannot be mapped (a required signal missing, an unknown unit, a bad file)."""


class RigMapping(BaseModel):
    """How a rig's signals map to the twin's (a YAML file the user edits for a rig)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    names: dict[str, str] = Field(
        default_factory=dict, description="twin signal → the rig's name (OPC UA browse name)"
    )
    paths: dict[str, str] = Field(
        default_factory=dict,
        description="twin signal → part of the node's browse path, to pick one of several nodes",
    )
    units: dict[str, str] = Field(
        default_factory=dict,
        description="twin signal → unit on the wire (WITS0; OPC UA nodes without EngineeringUnits)",
    )
    wits_codes: dict[str, str] = Field(
        default_factory=dict, description="twin signal → WITS0 record+item code, e.g. '0116'"
    )
    required: tuple[str, ...] = Field(REQUIRED, description="signals the rig must give")
    attitude: Literal["angles", "raw"] = Field(
        "angles",
        description="the downhole tool reports its attitude as angles (Inclination, Azimuth, "
        "tool faces) or as its raw accelerometer and magnetometer (AccelerometerX/Y/Z, "
        "MagnetometerX/Y/Z, body frame)",
    )
    depth_datum_m: float = Field(
        0.0, description="measured depth (from the rig's datum, e.g. RKB) where the bit tags rock"
    )
    block_position_at_tag_m: float = Field(
        0.0, description="HookPosition reading when the bit tags rock, m"
    )
    magnetic_below_inc_rad: float = Field(
        math.radians(5.0), ge=0.0, description="use the magnetic tool face below this inclination"
    )
    string_weight_n: float = Field(200.0, description="emulator: string weight for HookLoad, N")
    stale_s: float = Field(2.0, gt=0.0, description="no sample for this long → stale alarm")
    lost_s: float = Field(30.0, gt=0.0, description="no sample for this long → link lost")
    stuck_samples: int = Field(10, ge=2, description="identical readings in a row → stuck")
    stuck_signals: tuple[str, ...] = Field(
        ("Inclination", "Azimuth", "SurfaceTorque"),
        description="signals that vary every sample on a working rig (checked for stuck values)",
    )
    ranges: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="twin signal → plausible [min, max] in SI"
    )

    @field_validator("names", "paths", "units", "wits_codes", "ranges")
    @classmethod
    def _known_signals(cls, v: dict) -> dict:
        unknown = sorted(set(v) - set(SIGNALS))
        if unknown:
            raise ValueError(f"unknown signal(s) {unknown}; known: {sorted(SIGNALS)}")
        return v

    @field_validator("units")
    @classmethod
    def _known_units(cls, v: dict) -> dict:
        for sig, unit in v.items():
            u = canonical_unit(unit)
            if not same_dimension(u, SIGNALS[sig].si_unit):
                raise ValueError(f"{sig}: unit '{unit}' is not a unit of {SIGNALS[sig].si_unit}")
        return v

    def required_signals(self) -> tuple[str, ...]:
        """What each sample must hold: `required`, with the angles swapped for the raw sensors
        when `attitude` is raw."""
        if self.attitude == "angles":
            return tuple(self.required)
        return tuple(n for n in self.required if n not in ANGLES) + RAW_IMU

    def rig_name(self, signal: str) -> str:
        return self.names.get(signal, signal)

    def unit(self, signal: str) -> str:
        return canonical_unit(self.units.get(signal, SIGNALS[signal].wire_unit))

    def wits_code(self, signal: str) -> str | None:
        return self.wits_codes.get(signal, SIGNALS[signal].wits)

    def range(self, signal: str) -> tuple[float, float]:
        s = SIGNALS[signal]
        return self.ranges.get(signal, (s.lo, s.hi))


def load_mapping(path: str | Path | None) -> RigMapping:
    """Read a mapping YAML file (None → the defaults); MappingError names the bad field."""
    if path is None:
        return RigMapping()
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except OSError as exc:
        raise MappingError(f"{p}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise MappingError(f"{p}: not YAML ({exc})") from None
    try:
        return RigMapping.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "(top level)"
        raise MappingError(f"{p}: {where}: {err['msg']}") from None


def unit_factor(unit: str) -> float:
    """SI factor of a wire unit (after aliases); MappingError for an unknown one."""
    u = canonical_unit(unit)
    if u not in TO_SI:
        raise MappingError(f"unknown unit '{unit}' (known: {', '.join(sorted(TO_SI))})")
    return TO_SI[u]


def tool_faces(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Body attitude in {Ic} → what a directional tool reports: (inclination, azimuth, gravity
    tool face, magnetic tool face) of its axis and bend, rad (sim_core.guidance's definitions;
    a tool face is nan where undefined, e.g. the gravity tool face of a vertical axis)."""
    r = rot_i_body(phi, theta, psi)
    t_i, bend_i = r[:, 0], r @ BEND_BODY
    inc, az = inclination_azimuth(t_i)
    return inc, az, tool_face_gravity(t_i, bend_i), tool_face_magnetic(bend_i)


def attitude_from_tool_face(
    inc: float, az: float, tool_face: float, kind: str = "gravity", phi_near: float = 0.0
) -> tuple[float, float, float]:
    """The inverse of `tool_faces`: (inclination, azimuth, tool face of `kind` "gravity" or
    "magnetic") → body (φ, θ, ψ) in {Ic}, rad, φ on the turn nearest `phi_near`. ValueError where
    that tool face is undefined."""
    t_i = tangent_from_inclination_azimuth(inc, az)
    t_c = inertial_to_control(t_i)
    theta = -math.asin(max(-1.0, min(1.0, float(t_c[2]))))
    psi = math.atan2(float(t_c[1]), float(t_c[0]))
    bend_i = bend_direction_from_tool_face(t_i, tool_face, kind)
    if not np.all(np.isfinite(bend_i)):
        raise ValueError(f"{kind} tool face is undefined at inclination {inc:.3g} rad")
    phi = roll_for_bend_direction(theta, psi, inertial_to_control(bend_i))
    if not math.isfinite(phi):
        raise ValueError(f"{kind} tool face gives no bend direction")
    return unwrap_near(phi, phi_near), theta, psi


class SampleConverter:
    """Rig signals (SI, D-WIS names) → Measurement, one sample after another (see the table)."""

    def __init__(
        self,
        mapping: RigMapping,
        k_wc_n_m: float,
        k_hm_m_s_per_rpm: float,
        mag_ref_c: np.ndarray | None = None,
    ):
        """`mag_ref_c`: the Earth field's direction in {Ic} (`sensors.magnetic_reference_c` of
        the scenario's dip and declination), for a tool that reports raw vectors."""
        self.map = mapping
        self.k_wc = k_wc_n_m
        self.k_hm = k_hm_m_s_per_rpm
        self.mag_ref_c = mag_ref_c
        self.reset()

    def reset(self) -> None:
        self.t0: float | None = None
        self.last_t = 0.0
        self.last_hm = 0.0
        self.last_rpm = 0.0
        self.td_angle = 0.0
        self.phi = 0.0

    def _hm_pos(self, v: dict[str, float]) -> float:
        if "HookPosition" in v:
            return self.map.block_position_at_tag_m - v["HookPosition"]
        return v["BitDepth"] - self.map.depth_datum_m + max(0.0, v["WOB"]) / self.k_wc

    def _roll_attitude(self, v: dict[str, float], phi_pred: float) -> tuple[float, float, float]:
        inc, az = v["Inclination"], v["Azimuth"]
        order = ("MagneticToolFace", "ToolFace")
        if inc >= self.map.magnetic_below_inc_rad:
            order = order[::-1]
        for name in order:
            face = v.get(name)
            if face is None or not math.isfinite(face):
                continue
            kind = "gravity" if name == "ToolFace" else "magnetic"
            try:
                return attitude_from_tool_face(inc, az, face, kind, phi_near=phi_pred)
            except ValueError:
                continue
        # no usable tool face: the roll the top drive predicts, the axis from the survey angles
        _, theta, psi = attitude_from_tool_face(inc, az, 0.0, "magnetic", phi_near=phi_pred)
        return phi_pred, theta, psi

    def to_measurement(self, t_rig: float, v: dict[str, float]) -> RigMeasurement:
        """One accepted sample (rig time t_rig, s; values SI by D-WIS name) → Measurement."""
        if self.t0 is None:
            self.t0 = t_rig
            self.last_t = t_rig
            self.last_hm = self._hm_pos(v)
            self.last_rpm = v["SurfaceRPM"]
        dt = t_rig - self.last_t
        hm = self._hm_pos(v)
        rpm = v["SurfaceRPM"]
        hm_rpm = (hm - self.last_hm) / dt / self.k_hm if dt > 0 else 0.0
        self.td_angle += dt * 0.5 * (rpm + self.last_rpm) * RPM_TO_RAD_S
        phi_pred = self.phi + dt * rpm * RPM_TO_RAD_S
        acc = mag = None
        if self.map.attitude == "raw":
            acc, mag = raw_vectors(v)
            phi, theta, psi = self.raw_attitude(acc, mag, phi_pred)
        else:
            phi, theta, psi = self._roll_attitude(v, phi_pred)
        self.phi = phi
        self.last_t, self.last_hm, self.last_rpm = t_rig, hm, rpm
        return RigMeasurement(
            t_s=t_rig - self.t0,
            hm_pos_m=hm,
            hm_rpm=hm_rpm,
            td_rpm=rpm,
            td_angle_rad=self.td_angle,
            td_torque_nm=v["SurfaceTorque"],
            wob_n=v["WOB"],
            imu_phi=phi,
            imu_theta=theta,
            imu_psi=psi,
            acc_b=acc,
            mag_b=mag,
            utc_s=t_rig,
            rig=dict(v),
        )

    def raw_attitude(
        self, acc_b: np.ndarray, mag_b: np.ndarray, phi_near: float
    ) -> tuple[float, float, float]:
        """Body (φ, θ, ψ) in {Ic}, rad, from raw vectors (TRIAD), φ on the turn nearest
        `phi_near`. ValueError without the magnetic reference or for degenerate vectors."""
        if self.mag_ref_c is None:
            raise ValueError("raw accelerometer and magnetometer need the magnetic reference")
        phi, theta, psi = attitude_from_vectors(acc_b, mag_b, self.mag_ref_c)
        if not all(math.isfinite(a) for a in (phi, theta, psi)):
            raise ValueError("the accelerometer and magnetometer give no attitude")
        return unwrap_near(phi, phi_near), theta, psi


def raw_vectors(v: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The accelerometer (g) and magnetometer (scaled to a unit field) vectors of a sample's
    raw signals (SI by D-WIS-like name), body frame."""
    acc = np.array([v[n] for n in ACCELEROMETER], dtype=float)
    mag = np.array([v[n] for n in MAGNETOMETER], dtype=float)
    norm = float(np.linalg.norm(mag))
    return acc, mag / norm if norm > 0 else mag


class SignalEncoder:
    """The twin's sensor record → the signals an EDR and a directional tool report (emulator)."""

    ROP_WINDOW_S = 1.0

    EARTH_FIELD_T = 50e-6  # total field the raw magnetometer reads (its unit field × this)

    def __init__(self, mapping: RigMapping, k_wc_n_m: float, mag_ref_c: np.ndarray | None = None):
        """`mag_ref_c` (the Earth field in {Ic}) is needed for `attitude: raw` only."""
        self.map = mapping
        self.k_wc = k_wc_n_m
        self.mag_ref_c = mag_ref_c
        self.hole_md = -math.inf
        self.history: deque[tuple[float, float]] = deque()
        self.phi_prev = 0.0

    def signals(
        self, t_s: float, m: dict[str, float], raw: tuple | None = None
    ) -> dict[str, float]:
        """Measurement fields (t_s sim time; hm_pos_m, td_rpm, td_torque_nm, wob_n, imu_*) → SI
        values by D-WIS name. Non-finite inputs pass through as nan (a faulty sensor).

        `attitude: raw`: the tool's raw sensors instead of its angles — `raw` (acc in g, mag in
        unit field, body frame: the simulated IMU's own readings), or without them the vectors
        of the measured attitude (`sensors.vectors_from_attitude`)."""
        mp = self.map
        wob = m["wob_n"]
        bit_md = m["hm_pos_m"] - (max(0.0, wob) if math.isfinite(wob) else 0.0) / self.k_wc
        if math.isfinite(bit_md) and bit_md > self.hole_md:
            self.hole_md = bit_md
        hole = self.hole_md if math.isfinite(self.hole_md) else bit_md
        self.history.append((t_s, hole))
        while self.history and self.history[0][0] < t_s - self.ROP_WINDOW_S:
            self.history.popleft()
        t_old, h_old = self.history[0]
        rop = (hole - h_old) / (t_s - t_old) if t_s > t_old else 0.0
        out = {
            "BitDepth": mp.depth_datum_m + bit_md,
            "HoleDepth": mp.depth_datum_m + hole,
            "HookPosition": mp.block_position_at_tag_m - m["hm_pos_m"],
            "InstantaneousROP": rop,
            "HookLoad": mp.string_weight_n - wob,
            "WOB": wob,
            "SurfaceTorque": m["td_torque_nm"],
            "SurfaceRPM": m["td_rpm"],
        }
        if mp.attitude == "raw":
            out.update(self._raw(m, raw))
            return out
        inc, az, gtf, mtf = tool_faces(m["imu_phi"], m["imu_theta"], m["imu_psi"])
        out.update(Inclination=inc, Azimuth=az, MagneticToolFace=mtf)
        if math.isfinite(gtf):
            out["ToolFace"] = gtf
        return out

    def _raw(self, m: dict[str, float], raw: tuple | None) -> dict[str, float]:
        if raw is None or raw[0] is None or raw[1] is None:
            if self.mag_ref_c is None:
                raise ValueError("attitude: raw needs the magnetic reference")
            raw = vectors_from_attitude(m["imu_phi"], m["imu_theta"], m["imu_psi"], self.mag_ref_c)
        acc, mag = (np.asarray(x, dtype=float) for x in raw)
        out = {n: float(a) for n, a in zip(ACCELEROMETER, acc, strict=True)}
        out.update(
            {n: float(b) * self.EARTH_FIELD_T for n, b in zip(MAGNETOMETER, mag, strict=True)}
        )
        return out
