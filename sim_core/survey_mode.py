"""Automated survey mode (Drillbotics rule; SPEC §5, §13): stations from the downhole IMU.

The supervisor decides *when* (every `survey_interval_m` of the IMU's measured depth, and at
total depth) and runs the stages pickup → settle → measure (`supervisor.py`). This module holds
what happens in them:

- `survey_command`: lift `survey_pickup_m` off bottom, then hold the top drive and the hoist
  still (the downhole motor keeps turning off bottom, so drilling resumes without a spin-up);
- `SurveyTaker`: averages the IMU over the measuring window and turns the average into a
  station (MD, inclination, azimuth, tool face) with quality figures;
- `SurveyLog`: the stations of the well, their positions by minimum curvature
  (`survey.minimum_curvature`) from a vertical tie-in at the well centre, and the projection
  from the last station to the bit.

Where the IMU looks. The IMU sits in the BHA above the bend and reads the BHA axis. For a bent
motor sliding on a constant-curvature arc (curvature κ = 2α/(L1+L2), SPEC §2) the bit direction
leads the BHA axis by α, so the BHA axis is the hole tangent at α/κ = (L1+L2)/2 behind the bit;
when rotating the two coincide. A station is therefore booked at MD = bit MD − offset with the
offset `survey_sensor_offset_m` (default (L1+L2)/2). The bit is ahead of the last station by
at least that offset: guidance from the surveys projects the last station to the bit.
The model's BHA is a rigid body that tilts as soon as the bit builds, also while the point the
offset names is still in the vertical pilot, where the real hole would hold it vertical. So the
vertical pilot, drilled rotating (the hole straight along the BHA), is surveyed at the bit
(offset 0) down to a survey at the kick-off, and the directional stations start once the
offset point is below the kick-off (the supervisor schedules them by that surveyed MD).

Averaging and bias. The mean of the IMU angles (θ_m, ψ_m, φ_m) over the window is corrected
for the accelerometer bias the EKF has learnt (its bias states, SPEC §8): the attitude (θ, ψ) is
the solution of `sensors.gravity_tilt_angles(φ, θ, ψ, b̂) = (θ_m, ψ_m)` (Newton, numerical
2×2 Jacobian). Without bias states the raw mean is used.

Quality control (a survey is "qualified" when all hold; otherwise it is re-measured up to
`survey_max_retakes` times, and a survey that still fails is kept but flagged and left out of
the definitive survey):
- still and off bottom: the standard deviation of the IMU pitch and yaw readings over the
  window is below `QC_MAX_ANGLE_STD_RAD`, the bit (hoist position less the load cell's spring
  compression) moved less than `QC_MAX_BIT_MOVE_M`, and the WOB stayed below the on-bottom
  threshold;
- gravity total (physical IMU mode only, where raw vectors exist): |g| within
  `QC_GRAVITY_TOL` (fraction) of 1 g;
- magnetic dip (physical mode): within `QC_DIP_TOL_DEG` of the scenario's dip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_core.config import NoiseConfig, Scenario
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.estimation import Estimate
from sim_core.frames import bit_direction_i, body_axis_i, cross, inclination_azimuth, norm
from sim_core.guidance import (
    DEFAULT_MAGNETIC_BELOW_INC_RAD,
    TargetGuidance,
    guidance_for_targets,
    tool_face_gravity,
    tool_face_magnetic,
)
from sim_core.model import ModelParams, ParamStore, as_store
from sim_core.plant import Command
from sim_core.sensors import Measurement, gravity_tilt_angles
from sim_core.survey import SurveyStation, dls_rad_m, minimum_curvature
from sim_core.units import G0_M_S2

QC_MAX_ANGLE_STD_RAD = 0.05
QC_MAX_BIT_MOVE_M = 0.001
QC_GRAVITY_TOL = 0.10
QC_DIP_TOL_DEG = 5.0

TIE_IN = SurveyStation(md_m=0.0, inclination_rad=0.0, azimuth_rad=0.0)


def sensor_offset_m(sc: Scenario) -> float:
    """Distance from the bit back to the point the survey reads (m); see the module docstring."""
    off = sc.operation.survey_sensor_offset_m
    return 0.5 * (sc.bha.l1_m + sc.bha.l2_m) if off is None else off


def survey_command(ctx: ControlContext, simple, stage: str | None) -> ControlOutput:
    """Commands in SURVEY: pick up at the hoisting speed, then hold everything still."""
    hm = simple.hoist(ctx, ctx.scenario.operation.hoist_speed_rpm) if stage == "pickup" else 0.0
    return ControlOutput(Command(0.0, hm, True), slide_fraction=0.0, sliding=False, status=stage)


# ----------------------------------------------------------------------------- one station
@dataclass
class SurveyRecord:
    """One survey: the station, where the bit was, and the quality figures."""

    station: SurveyStation  # MD of the IMU's reading point, inclination, azimuth, tool face
    bit_md_m: float  # bit MD during the survey (off bottom)
    hole_md_m: float  # hole depth when the survey was taken
    sensor_offset_m: float
    n_samples: int
    theta_std_rad: float  # spread of the IMU pitch readings over the window
    psi_std_rad: float
    bit_move_m: float  # how far the bit moved during the window
    tool_face_mode: str  # "gravity" or "magnetic"
    bias_used: tuple[float, ...]  # EKF accelerometer bias applied (b_x, b_y, b_z; g units)
    gravity_total_m_s2: float | None = None  # physical IMU mode only
    magnetic_dip_deg: float | None = None  # physical IMU mode only
    qualified: bool = True
    qc_reason: str = ""
    retakes: int = 0
    position_i: tuple[float, float, float] | None = None  # by minimum curvature, {I}
    guidance: list[TargetGuidance] = field(default_factory=list)  # from this station, at the bit
    error: StationError | None = None  # the error model's tilt errors at this station
    position_cov_i: np.ndarray | None = None  # 3×3 (m²) of position_i, error model

    def as_dict(self) -> dict:
        s = self.station
        return {
            "t_s": s.t_s,
            "md_m": s.md_m,
            "inclination_deg": math.degrees(s.inclination_rad),
            "azimuth_deg": math.degrees(s.azimuth_rad) % 360.0,
            "tool_face_deg": None
            if s.tool_face_rad is None or math.isnan(s.tool_face_rad)
            else math.degrees(s.tool_face_rad),
            "tool_face_mode": self.tool_face_mode,
            "bit_md_m": self.bit_md_m,
            "hole_md_m": self.hole_md_m,
            "n_samples": self.n_samples,
            "theta_std_rad": self.theta_std_rad,
            "psi_std_rad": self.psi_std_rad,
            "bit_move_m": self.bit_move_m,
            "gravity_total_m_s2": self.gravity_total_m_s2,
            "magnetic_dip_deg": self.magnetic_dip_deg,
            "qualified": self.qualified,
            "qc_reason": self.qc_reason,
            "retakes": self.retakes,
            "position_i": self.position_i,
            "sigma_inc_deg": _deg_or_none(s.sigma_inc_rad),
            "sigma_az_deg": _deg_or_none(s.sigma_az_rad),
            "position_sigma_m": None
            if self.position_cov_i is None
            else [math.sqrt(max(v, 0.0)) for v in np.diag(self.position_cov_i)],
        }


def _deg_or_none(a: float | None) -> float | None:
    return None if a is None or not math.isfinite(a) else math.degrees(a)


def correct_tilt_for_bias(
    phi: float, theta_m: float, psi_m: float, bias, iterations: int = 6
) -> tuple[float, float]:
    """(θ, ψ) whose IMU reading with accelerometer bias b is (θ_m, ψ_m) (Newton).

    `bias`: (b_x, b_y, b_z) or (b_y, b_z) with b_x = 0 (g units, body frame).
    """
    b = tuple(float(v) for v in bias) if len(bias) == 3 else (0.0, float(bias[0]), float(bias[1]))
    if b == (0.0, 0.0, 0.0):
        return theta_m, psi_m
    x = np.array([theta_m, psi_m], dtype=float)
    target = np.array([theta_m, psi_m])
    h = 1e-6
    for _ in range(iterations):
        f0 = np.array(gravity_tilt_angles(phi, x[0], x[1], b)) - target
        jac = np.empty((2, 2))
        for j in range(2):
            xp = x.copy()
            xp[j] += h
            jac[:, j] = (np.array(gravity_tilt_angles(phi, xp[0], xp[1], b)) - target - f0) / h
        x = x - np.linalg.solve(jac, f0)
        if float(np.max(np.abs(f0))) < 1e-12:
            break
    return float(x[0]), float(x[1])


# ----------------------------------------------------------------------------- error model
ERROR_MODEL = "drilltwin-MWD-1"


def error_model_description(noise: NoiseConfig, n_samples: int | None = None) -> str:
    """The survey error model in words, for the survey header (ISCWSA MWD idea, this IMU)."""
    n = "N" if n_samples is None else str(n_samples)
    return (
        f"{ERROR_MODEL} (ISCWSA MWD style, fitted to the rig's IMU): accelerometer noise "
        f"{noise.acc_noise:g} g per axis averaged over the {n} samples of a station (random, "
        "station to station); accelerometer bias residual after the EKF's bias estimate "
        "(systematic: one error for the whole well, each station weighted by its own "
        "residual σ, prior bias "
        f"{noise.acc_bias:g} g); roll-bias residual of the EKF (random; magnetometer bias "
        f"{noise.mag_bias:g} rad, noise {noise.mag_noise:g} rad). Positions by minimum "
        "curvature with the errors carried to first order (1σ)"
    )


@dataclass(frozen=True)
class StationError:
    """Error of one station's BHA tilt (θ, ψ in {Ic}, rad): random covariance (2×2) and the
    systematic weights (2×3, rad per unit of a standard-normal bias error, shared by all
    stations of the well)."""

    theta_rad: float
    psi_rad: float
    random_cov: np.ndarray
    bias_weights: np.ndarray

    @property
    def cov(self) -> np.ndarray:
        """Total tilt covariance at this station (rad²)."""
        return self.random_cov + self.bias_weights @ self.bias_weights.T

    def inc_az_cov(self) -> np.ndarray:
        """Covariance (2×2, rad²) of (inclination, azimuth) (azimuth is wide near vertical)."""
        k = inc_az_jacobian(self.theta_rad, self.psi_rad)
        return k @ self.cov @ k.T


def inc_az(theta: float, psi: float) -> np.ndarray:
    """(inclination, azimuth) of the BHA axis at pitch θ, yaw ψ in {Ic} (rad)."""
    return np.array(inclination_azimuth(body_axis_i(theta, psi)))


def inc_az_jacobian(theta: float, psi: float) -> np.ndarray:
    """∂(inclination, azimuth)/∂(θ, ψ) of the BHA axis (2×2, forward differences)."""
    h = 1e-7
    base = inc_az(theta, psi)
    k = np.empty((2, 2))
    for j, (dt, dp) in enumerate(((h, 0.0), (0.0, h))):
        d = inc_az(theta + dt, psi + dp) - base
        d[1] = math.remainder(d[1], 2.0 * math.pi)
        k[:, j] = d / h
    return k


def _tilt_jacobians(phi: float, theta: float, psi: float, bias) -> tuple[np.ndarray, ...]:
    """∂(θ_m, ψ_m)/∂(θ, ψ), ∂/∂b (2×3) and ∂/∂φ (2,) of the IMU model (central differences)."""
    h = 1e-7
    x0 = np.array([phi, theta, psi, *bias], dtype=float)

    def f(x):
        return np.array(gravity_tilt_angles(x[0], x[1], x[2], (x[3], x[4], x[5])))

    cols = []
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        cols.append((f(x0 + e) - f(x0 - e)) / (2.0 * h))
    jac = np.column_stack(cols)
    return jac[:, 1:3], jac[:, 3:6], jac[:, 0]


def station_error(
    phi: float,
    theta: float,
    psi: float,
    bias,
    n_samples: int,
    acc_noise: float,
    bias_cov: np.ndarray,
    roll_var: float,
) -> StationError:
    """Error of a station's tilt from the IMU model (the ISCWSA idea: each source's weight).

    The station solves θ_m = h(φ, θ, ψ, b̂) for (θ, ψ) (`correct_tilt_for_bias`), so with
    G = ∂h/∂(θ, ψ), J_b = ∂h/∂b, j_φ = ∂h/∂φ (2×2, 2×3, 2):
        random      G⁻¹·(v_acc²/N·J_b·J_bᵀ + σ_φ²·j_φ·j_φᵀ)·G⁻ᵀ
        systematic  G⁻¹·J_b·L,  L·Lᵀ = the residual bias covariance (EKF)
    """
    g, jb, jphi = _tilt_jacobians(phi, theta, psi, bias)
    gi = np.linalg.inv(g)
    rnd = acc_noise**2 / max(n_samples, 1) * (jb @ jb.T) + roll_var * np.outer(jphi, jphi)
    w, v = np.linalg.eigh(0.5 * (bias_cov + bias_cov.T))
    ell = v * np.sqrt(np.clip(w, 0.0, None))
    return StationError(theta, psi, gi @ rnd @ gi.T, gi @ jb @ ell)


class SurveyTaker:
    """Collects the IMU over one measuring window and turns it into a `SurveyRecord`."""

    def __init__(self, sc: Scenario, store: ParamStore | ModelParams):
        self.sc = sc
        self.store = as_store(store)
        self.offset = sensor_offset_m(sc)
        self.start()

    def start(self) -> None:
        self.theta: list[float] = []
        self.psi: list[float] = []
        self.phi: list[float] = []
        self.wob: list[float] = []
        self.bit_md: list[float] = []
        self.acc: list[np.ndarray] = []
        self.mag: list[np.ndarray] = []

    def add(self, m: Measurement, est: Estimate) -> None:
        self.theta.append(m.imu_theta)
        self.psi.append(m.imu_psi)
        self.phi.append(m.imu_phi)
        self.wob.append(m.wob_n)
        self.bit_md.append(est.bit_md_m)
        if m.acc_b is not None:
            self.acc.append(np.asarray(m.acc_b, dtype=float))
        if m.mag_b is not None:
            self.mag.append(np.asarray(m.mag_b, dtype=float))

    def mean_reading(self) -> np.ndarray:
        """Mean IMU reading (φ_m, θ_m, ψ_m) over the window, rad."""
        return np.array([np.mean(self.phi), np.mean(self.theta), np.mean(self.psi)])

    def finish(
        self, t_s: float, est: Estimate, retakes: int = 0, offset_m: float | None = None
    ) -> SurveyRecord:
        """The station from the samples collected since `start()`, booked `offset_m` (default
        the scenario's sensor offset) behind the bit."""
        offset = self.offset if offset_m is None else offset_m
        n = len(self.theta)
        if n == 0:
            raise ValueError("no IMU samples in the survey window")
        # the roll the bias turns with: the measured roll less the EKF's roll bias
        phi = float(np.mean(self.phi)) - est.mag_bias_rad
        th_m, ps_m = float(np.mean(self.theta)), float(np.mean(self.psi))
        bias = tuple(float(b) for b in est.acc_bias)
        theta, psi = correct_tilt_for_bias(phi, th_m, ps_m, bias)
        p = est.p if est.p is not None else np.diag(np.concatenate([est.p_diag, np.zeros(4)]))
        err = station_error(
            phi, theta, psi, bias, n, self.sc.noise.acc_noise, p[6:9, 6:9], float(p[3, 3])
        )
        sig = np.sqrt(np.diag(err.inc_az_cov()))
        t_i = body_axis_i(theta, psi)
        inc, az = inclination_azimuth(t_i)
        bend = bit_direction_i(phi, theta, psi, self.store.params.alpha_rad)  # the BHA now
        bend = bend - float(bend @ t_i) * t_i
        if inc < DEFAULT_MAGNETIC_BELOW_INC_RAD:
            tf, tf_mode = tool_face_magnetic(bend), "magnetic"
        else:
            tf, tf_mode = tool_face_gravity(t_i, bend), "gravity"
        g_tot = dip = None
        reasons = []
        th_std = float(np.std(self.theta))
        ps_std = float(np.std(self.psi))
        move = float(max(self.bit_md) - min(self.bit_md))
        if max(th_std, ps_std) > QC_MAX_ANGLE_STD_RAD:
            reasons.append(f"IMU not still (std {max(th_std, ps_std):.3f} rad)")
        if move > QC_MAX_BIT_MOVE_M:
            reasons.append(f"bit moved {1000 * move:.1f} mm")
        if max(self.wob) > self.sc.operation.on_bottom_wob_n:
            reasons.append(f"on bottom (WOB {max(self.wob):.1f} N)")
        nz = self.sc.noise
        if self.acc:
            a = np.mean(self.acc, axis=0)
            g_tot = float(np.linalg.norm(a)) * G0_M_S2
            if abs(g_tot / G0_M_S2 - 1.0) > QC_GRAVITY_TOL:
                reasons.append(f"gravity total {g_tot:.2f} m/s²")
            if self.mag:
                mg = np.mean(self.mag, axis=0)
                cosang = float(a @ mg) / (float(np.linalg.norm(a)) * float(np.linalg.norm(mg)))
                dip = 90.0 - math.degrees(math.acos(max(-1.0, min(1.0, cosang))))
                if abs(dip - nz.magnetic_dip_deg) > QC_DIP_TOL_DEG:
                    reasons.append(f"magnetic dip {dip:.1f}° (expected {nz.magnetic_dip_deg:.1f}°)")
        bit_md = float(np.mean(self.bit_md))
        station = SurveyStation(
            md_m=bit_md - offset,
            inclination_rad=inc,
            azimuth_rad=az,
            tool_face_rad=tf,
            gravity_total=g_tot,
            t_s=t_s,
            sigma_inc_rad=float(sig[0]),
            sigma_az_rad=float(sig[1]),
        )
        return SurveyRecord(
            station=station,
            bit_md_m=bit_md,
            hole_md_m=est.md_m,
            sensor_offset_m=offset,
            n_samples=n,
            theta_std_rad=th_std,
            psi_std_rad=ps_std,
            bit_move_m=move,
            tool_face_mode=tf_mode,
            bias_used=bias,
            gravity_total_m_s2=g_tot,
            magnetic_dip_deg=dip,
            qualified=not reasons,
            qc_reason="; ".join(reasons),
            retakes=retakes,
            error=err,
        )


# ----------------------------------------------------------------------------- the well
class SurveyLog:
    """The well's survey: a vertical tie-in at the well centre, then the recorded stations."""

    def __init__(self, tie_in: SurveyStation = TIE_IN, start_i=(0.0, 0.0, 0.0)):
        self.tie_in = tie_in
        self.start_i = tuple(float(c) for c in start_i)
        self.records: list[SurveyRecord] = []

    def add(self, rec: SurveyRecord) -> SurveyRecord:
        """Book a record; a qualified one deeper than the last station gets its position
        and the position's covariance from the error model."""
        self.records.append(rec)
        stations = self.stations()
        if rec.qualified and stations and stations[-1] is rec.station:
            p = minimum_curvature(stations, self.start_i)[-1]
            rec.position_i = (float(p[0]), float(p[1]), float(p[2]))
            rec.position_cov_i = self.position_covariances()[-1]
        return rec

    def position_covariances(self) -> np.ndarray:
        """(N, 3, 3) covariance (m²) of `positions_i()` by the error model (ISCWSA idea).

        Each station's tilt error moves every station below it; with D_k = ∂p/∂(θ, ψ)_k (by
        central differences of minimum curvature), the random terms add station by station,
        Σ_k D_k·C_k·D_kᵀ, and the systematic ones first as vectors, M = Σ_k D_k·W_k, then
        M·Mᵀ. The tie-in is exact.
        """
        recs = self.definitive()
        stations = self.stations()
        n = len(stations)
        cov = np.zeros((n, 3, 3))
        if not recs:
            return cov
        sys_m = np.zeros((n, 3, 3))
        h = 1e-7
        for k, rec in enumerate(recs, start=1):
            err = rec.error
            if err is None:
                continue
            d = np.zeros((n, 3, 2))
            for j in range(2):
                cols = []
                for sgn in (1.0, -1.0):
                    th = err.theta_rad + (sgn * h if j == 0 else 0.0)
                    ps = err.psi_rad + (sgn * h if j == 1 else 0.0)
                    inc, az = inclination_azimuth(body_axis_i(th, ps))
                    st = list(stations)
                    st[k] = SurveyStation(
                        md_m=stations[k].md_m, inclination_rad=inc, azimuth_rad=az
                    )
                    cols.append(minimum_curvature(st, self.start_i))
                d[:, :, j] = (cols[0] - cols[1]) / (2.0 * h)
            cov += np.einsum("nij,jk,nlk->nil", d, err.random_cov, d)
            sys_m += np.einsum("nij,jk->nik", d, err.bias_weights)
        return cov + np.einsum("nij,nkj->nik", sys_m, sys_m)

    def definitive(self) -> list[SurveyRecord]:
        """The qualified records in increasing MD (a station at or above the previous is
        dropped: minimum curvature needs increasing MD)."""
        out: list[SurveyRecord] = []
        last_md = self.tie_in.md_m
        for r in self.records:
            if r.qualified and r.station.md_m > last_md:
                out.append(r)
                last_md = r.station.md_m
        return out

    def stations(self) -> list[SurveyStation]:
        """Tie-in plus the definitive stations."""
        return [self.tie_in] + [r.station for r in self.definitive()]

    def positions_i(self) -> np.ndarray:
        """(N, 3) positions in {I} of `stations()` by minimum curvature."""
        return minimum_curvature(self.stations(), self.start_i)

    def __len__(self) -> int:
        return len(self.definitive())

    def projected_to_bit(
        self, bit_md_m: float, bit_tangent_i: np.ndarray | None = None
    ) -> tuple[np.ndarray, SurveyStation]:
        """Bit position ({I}) and station at `bit_md_m`, projected from the last station.

        With `bit_tangent_i` (the hole direction at the bit, e.g. the estimate's), the hole is
        taken as the minimum-curvature arc from the last station's tangent to it; without, the
        last interval's curvature is continued in its own plane (straight after a single
        station). MD below the last station's gives the last station.
        """
        stations = self.stations()
        pos = minimum_curvature(stations, self.start_i)
        last = stations[-1]
        ds = bit_md_m - last.md_m
        if ds <= 0.0:
            return pos[-1], last
        t1 = last.tangent_i
        if bit_tangent_i is not None:
            t2 = np.asarray(bit_tangent_i, dtype=float)
            t2 = t2 / np.linalg.norm(t2)
        elif len(stations) >= 2:
            t0 = stations[-2].tangent_i
            k = float(dls_rad_m(stations[-2:])[0])
            axis = cross(t0, t1)
            na = norm(axis)
            if na < 1e-12 or not math.isfinite(k):
                t2 = t1
            else:
                axis /= na
                ang = k * ds
                t2 = t1 * math.cos(ang) + cross(axis, t1) * math.sin(ang)
        else:
            t2 = t1
        inc, az = inclination_azimuth(t2)
        bit = SurveyStation(md_m=bit_md_m, inclination_rad=inc, azimuth_rad=az)
        p = minimum_curvature([last, bit], pos[-1])[-1]
        return p, bit


# ----------------------------------------------------------------------------- the SURVEY mode
def survey_guidance(
    log: SurveyLog, est: Estimate, tangent_i: np.ndarray, targets_i: np.ndarray, dls_rad_m: float
) -> list[TargetGuidance]:
    """Guidance from the last survey station projected to the bit (empty before one)."""
    if not len(log):
        return []
    p, st = log.projected_to_bit(est.md_m, tangent_i)
    return guidance_for_targets(p, st.tangent_i, targets_i, dls_rad_m)


class SurveyStage:
    """What the twin does in SURVEY: the taker's measuring window, quality control and retakes,
    the booking into the well's survey log and, optionally, the estimator's update with the
    station (the mean reading with its covariance R/N, in place of the window's readings)."""

    def __init__(self, sc: Scenario, store: ParamStore, estimator, targets_i: np.ndarray):
        self.sc = sc
        self.store = store
        self.estimator = estimator
        self.targets_i = targets_i
        self.taker = SurveyTaker(sc, store)
        self.reset()

    def reset(self) -> None:
        self.log = SurveyLog()
        self.taker.start()
        self._measuring = False  # the supervisor's stage was "measure" when this tick began

    @property
    def holds_imu(self) -> bool:
        """This tick's IMU reading goes into a station that will update the estimator: the
        estimator must only predict with it (the station carries it, once)."""
        return self._measuring and self.sc.operation.survey_update_estimator

    def step(self, ctx: ControlContext, simple, sup) -> tuple[ControlOutput, SurveyRecord | None]:
        """One tick in SURVEY: the command, and the record booked this tick (if any).

        The station averages the readings of the ticks that began in the "measure" stage,
        the window closing on the tick the supervisor reports it ready.
        """
        booked = None
        if sup.entered:
            self.taker.start()
        if self._measuring:
            self.taker.add(ctx.meas, ctx.est)
        if sup.survey_ready:
            booked = self._book(ctx, sup)
        self._measuring = sup.survey_stage == "measure"
        return survey_command(ctx, simple, sup.survey_stage), booked

    def _book(self, ctx: ControlContext, sup) -> SurveyRecord | None:
        est = ctx.est
        rec = self.taker.finish(
            ctx.t_s, est, retakes=sup.survey_retakes, offset_m=sup.sensor_offset()
        )
        if not rec.qualified and sup.retake_survey(ctx.t_s, rec.qc_reason):
            self.taker.start()
            return None
        self.log.add(rec)
        if rec.position_i is None:
            return rec
        dls = self.store.params.dls_rad_m
        rec.guidance = survey_guidance(self.log, est, ctx.tangent_i, self.targets_i, dls)
        if self.sc.operation.survey_update_estimator:
            self.estimator.station_update(self.taker.mean_reading(), rec.n_samples)
        return rec
