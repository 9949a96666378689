"""Scenario and parameter models (typed, validated, loaded from YAML).

A scenario file holds everything that defines a run: rig, BHA, targets, path method, controller,
gains, noise and seeds, events. Units are in the field names (SI inside; RPM for motor speeds).
Unknown keys are errors, so a typo names the field instead of being silently ignored.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from sim_core.mechanics import (
    BUILD_TVD_M,
    MATERIALS,
    DrillStringLimits,
    PipeGeometry,
    min_radius_of_curvature,
)
from sim_core.units import BAR_PA, INCH_M

DEFAULT_SURVEY_INTERVAL_M = 0.025  # Drillbotics survey interval used by the twin (2.5 cm)


# Limits on what a scenario may hold: a run is bounded in size whatever a file or a request says.
MAX_TARGETS = 20
MAX_NAME_CHARS = 200
MAX_DESCRIPTION_CHARS = 10_000
MAX_EVENTS = 100
MAX_BENT_ANGLES = 20
MAX_SCENARIO_FILE_BYTES = 1_000_000
MAX_NESTING = 32  # mappings and lists inside each other (a scenario needs 4)
MAX_NODES = 100_000  # values in one scenario document, counted through YAML aliases
MAX_HORIZONTAL_M = 5.0  # target coordinates: the rig's rock block is well inside these
MAX_DEPTH_M = 5.0
MAX_SEED = 2**32 - 1


class _Strict(BaseModel):
    # no NaN or infinity anywhere: a non-finite number is never a physical value
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class BHAConfig(_Strict):
    """Bottom-hole assembly with a bent motor (thesis §3.2.1.1, eq. 3.4: DLS = 2α/(L1+L2))."""

    bent_angle_deg: float = Field(5.1, gt=0.0, le=15.0, description="bent-sub angle α, deg")
    l1_m: float = Field(0.15, ge=0.005, le=2.0, description="stabiliser to bend, m")
    l2_m: float = Field(0.085, ge=0.005, le=2.0, description="bend to bit, m")
    bent_angles_available_deg: list[Annotated[float, Field(gt=0.0, le=15.0)]] = Field(
        default_factory=lambda: [3.0, 4.0, 5.1, 6.0, 8.0],
        min_length=1,
        max_length=MAX_BENT_ANGLES,
        description="the bent subs on the rig floor, deg (rig-floor choice; planner's candidates)",
    )
    wob_build_fraction: float = Field(
        0.2,
        ge=0.0,
        le=10.0,
        description="extra build at P_nom + wob_build_span_n, as a fraction of DLS",
    )
    p_nom_n: float = Field(
        30.0, ge=0.0, le=10_000.0, description="nominal WOB above which WOB adds build, N"
    )
    wob_build_span_n: float = Field(
        20.0, gt=0.0, le=10_000.0, description="WOB span over which build saturates, N"
    )


class RigConfig(_Strict):
    """Hoisting system, load cell and top drive (thesis §4.2–4.3, §6.2.3)."""

    hm_lead_m: float = Field(0.09, le=1.0, gt=0.0, description="ball-screw lead")
    hm_screw_diameter_m: float = Field(0.3, le=2.0, gt=0.0, description="ball-screw diameter d_bs")
    k_wc_n_m: float = Field(1000.0, le=1.0e7, gt=0.0, description="load-cell spring constant K_wc")
    hm_speed_limit_rpm: float = Field(
        60.0, le=10_000.0, gt=0.0, description="HM speed command limit"
    )
    hm_accel_limit_rpm_s: float = Field(
        200.0, le=100_000.0, gt=0.0, description="HM command rate limit"
    )
    td_speed_limit_rpm: float = Field(
        120.0, le=10_000.0, gt=0.0, description="TD speed command limit"
    )
    td_accel_limit_rpm_s: float = Field(
        240.0, le=100_000.0, gt=0.0, description="TD command rate limit"
    )
    start_height_m: float = Field(0.01, le=1.0, ge=0.0, description="bit above the rock at t = 0")
    downhole_motor_spinup_s: float = Field(
        2.0, le=60.0, ge=0.0, description="downhole motor spin-up time"
    )
    td_stall_torque_nm: float = Field(7.24, le=1000.0, gt=0.0)
    td_peak_torque_nm: float = Field(19.7, le=1000.0, gt=0.0)


class ROPConfig(_Strict):
    """Rate of penetration (SPEC §3)."""

    model: Literal["thesis", "wob_rpm"] = "thesis"
    nominal_m_s: float = Field(
        0.0067 / 60.0 * 10.0,
        le=0.1,
        gt=0.0,
        description="thesis: 0.67 cm/min × 10 to speed runs up",
    )
    wob_ref_n: float = Field(
        30.0, le=10_000.0, gt=0.0, description="WOB at which wob_rpm gives nominal ROP"
    )
    wob_exponent: float = Field(1.0, le=5.0, ge=0.0, description="wob_rpm: ROP ∝ (WOB/wob_ref)^a")
    torque_nm_at_nominal: float = Field(
        0.21, le=1000.0, ge=0.0, description="bit torque at nominal WOB"
    )


class NoiseConfig(_Strict):
    """Sensor and process noise (SPEC §4, thesis §8.3). Zero everywhere = noise-free."""

    imu_mode: Literal["thesis", "physical"] = "thesis"
    acc_bias: float = Field(
        0.0, ge=-1.0, le=1.0, description="accelerometer bias per axis (units of g)"
    )
    acc_noise: float = Field(0.0, le=1.0, ge=0.0, description="accelerometer white-noise std (g)")
    mag_bias: float = Field(
        0.0, ge=-math.pi, le=math.pi, description="thesis mode: roll bias (rad); physical: per axis"
    )
    mag_noise: float = Field(0.0, le=1.0, ge=0.0, description="thesis mode: roll noise std (rad)")
    gyro_bias_rad_s: float = Field(
        0.0, ge=-1.0, le=1.0, description="physical mode gyro bias per axis"
    )
    gyro_noise_rad_s: float = Field(0.0, le=1.0, ge=0.0)
    random_bias_direction: bool = Field(
        False, description="draw each axis's bias sign from the seed instead of all +bias"
    )
    w_omega: float = Field(
        0.0,
        le=1.0,
        ge=0.0,
        description="process noise power on Euler rates, rad²/s (spectral density)",
    )
    w_pos: float = Field(
        0.0, le=1.0, ge=0.0, description="process noise power on position rates, m²/s"
    )
    wob_noise_n: float = Field(0.0, le=1000.0, ge=0.0, description="load-cell noise std")
    encoder_noise_m: float = Field(0.0, le=0.1, ge=0.0, description="HM position noise std")
    td_torque_noise_nm: float = Field(0.0, le=100.0, ge=0.0)
    magnetic_dip_deg: float = Field(
        72.0, ge=-90.0, le=90.0, description="physical mode Earth-field dip"
    )
    magnetic_declination_deg: float = Field(0.0, ge=-180.0, le=180.0)
    magnetic_total_field_nt: float = Field(50000.0, le=1.0e6, gt=0.0)


class OperationConfig(_Strict):
    """Supervisor thresholds and set points (thesis §6.3, §7.6; SPEC §5)."""

    t_tag_n: float = Field(30.0, le=10_000.0, gt=0.0, description="tag-rock WOB threshold")
    hoist_height_m: float = Field(0.1, le=1.0, gt=0.0, description="HOIST_UP lift h")
    vertical_terminate_hoist_m: float = Field(0.02, le=1.0, gt=0.0, description="h_vt after pilot")
    pilot_depth_m: float = Field(
        4 * INCH_M, le=MAX_DEPTH_M, gt=0.0, description="pilot hole depth (4 in)"
    )
    td_vertical_rpm: float = Field(
        60.0, ge=-1000.0, le=1000.0, description="TD speed while drilling the pilot"
    )
    wob_ref_n: float = Field(30.0, le=10_000.0, gt=0.0, description="WOB set point while drilling")
    orient_tolerance_rad: float = Field(0.05, le=math.pi, gt=0.0)
    orient_settle_s: float = Field(
        1.0, le=600.0, ge=0.0, description="time inside tolerance to finish"
    )
    rop_low_fraction: float = Field(0.3, gt=0.0, lt=1.0, description="ROP < this × nominal → low")
    rop_low_time_s: float = Field(3.0, le=3600.0, gt=0.0, description="how long ROP must stay low")
    on_bottom_wob_n: float = Field(
        10.0, le=10_000.0, gt=0.0, description="WOB above which the bit is on bottom"
    )
    wob_limit_n: float = Field(
        80.0, le=100_000.0, gt=0.0, description="WOB above this → safety sequence"
    )
    torque_limit_nm: float = Field(
        5.0, le=10_000.0, gt=0.0, description="TD torque above this → safety"
    )
    approach_speed_rpm: float = Field(
        20.0, le=10_000.0, gt=0.0, description="HM speed limit off bottom"
    )
    hoist_speed_rpm: float = Field(20.0, le=10_000.0, gt=0.0, description="HM speed hoisting up")
    terminate_speed_rpm: float = Field(
        10.0, le=10_000.0, gt=0.0, description="HM speed pulling out"
    )
    terminate_lift_m: float = Field(
        0.05, le=1.0, gt=0.0, description="pull-out height before FINISHED"
    )
    max_safety_sequences: int = Field(10, le=1000, ge=0, description="give up after this many")
    survey_interval_m: float | None = Field(
        DEFAULT_SURVEY_INTERVAL_M,
        le=MAX_DEPTH_M,
        ge=0.001,
        description="SURVEY every this MD while drilling (the Drillbotics rule asks for "
        "automated surveys; default 2.5 cm); null: no surveys, the thesis's operation",
    )
    survey_pickup_m: float = Field(0.005, le=0.5, gt=0.0, description="SURVEY: lift off bottom")
    survey_settle_s: float = Field(
        1.0, le=600.0, ge=0.0, description="SURVEY: hold still before measuring"
    )
    survey_average_s: float = Field(
        2.0, le=600.0, gt=0.0, description="SURVEY: average the IMU this long"
    )
    survey_sensor_offset_m: float | None = Field(
        None,
        le=4.0,
        ge=0.0,
        description="bit to the point whose hole direction the IMU (BHA axis) reads; None: "
        "(L1+L2)/2, where the BHA above the bend is tangent to a constant-curvature hole",
    )
    survey_at_td: bool = Field(True, description="take a last survey at total depth")
    survey_max_retakes: int = Field(1, le=10, ge=0, description="re-measure a survey that fails QC")
    survey_update_estimator: bool = Field(
        False,
        description="each station updates the EKF as one measurement (the window's mean "
        "reading, covariance R/N) in place of the window's readings",
    )


Gain = Annotated[float, Field(ge=-1.0e4, le=1.0e4)]


class GainsPID(_Strict):
    kp: Gain
    ki: Gain
    kd: Gain


class MPCConfig(_Strict):
    """Linear MPC and NMPC settings (thesis §6.5.3, §7.3.2–7.3.3, §8.2.2; SPEC §7).

    Errors are scaled before weighting: positions by `position_scale_m`, WOB by `wob_scale_n`,
    angles in rad, TD/HM speeds by their limits; each weight multiplies a squared scaled error.
    """

    ts_s: float = Field(1.0, le=60.0, ge=0.01, description="controller sample time Ts")
    prediction_horizon: int = Field(10, ge=1, le=200)
    control_horizon: int = Field(5, ge=1, le=200, description="moves; the last is held")
    tail_step_s: float = Field(
        15.0,
        le=600.0,
        ge=0.01,
        description="length of the prediction steps after the control horizon (tool face "
        "held, slide fraction and HM held); Ts gives the thesis's uniform grid",
    )
    w_x: float = Field(
        1.0, le=1.0e6, ge=0.0, description="x_c (along the hole) error to the reference"
    )
    w_y: float = Field(0.5, le=1.0e6, ge=0.0)
    w_z: float = Field(0.5, le=1.0e6, ge=0.0)
    w_phi: float = Field(1.0, le=1.0e6, ge=0.0, description="tool-face error to φ_r (rad²)")
    w_theta: float = Field(0.0, le=1.0e6, ge=0.0)
    w_psi: float = Field(0.0, le=1.0e6, ge=0.0)
    w_wob: float = Field(5.0, le=1.0e6, ge=0.0, description="WOB error to the set point")
    w_aim: float = Field(
        1.0,
        le=1.0e6,
        ge=0.0,
        description="terminal miss of the predicted hole direction at the aim point",
    )
    w_target: float = Field(
        1.0,
        le=1.0e6,
        ge=0.0,
        description="terminal shortfall of the next target beyond the BHA's reach",
    )
    w_slide: float = Field(
        10.0,
        le=1.0e6,
        ge=0.0,
        description="slide share vs the share the arc to the aim point needs",
    )
    target_reach_margin: float = Field(
        0.8, gt=0.0, le=1.0, description="share of the BHA's DLS counted as available"
    )
    position_scale_m: float = Field(1e-2, le=10.0, gt=0.0)
    wob_scale_n: float = Field(2.0, le=10_000.0, gt=0.0)
    r_td: float = Field(0.1, le=1.0e6, ge=0.0, description="rate weight, TD (per TD limit)")
    r_hm: float = Field(0.1, le=1.0e6, ge=0.0, description="rate weight, HM (per HM limit)")
    r_slide: float = Field(0.1, le=1.0e6, ge=0.0, description="rate weight, slide fraction")
    td_limit_rpm: float = Field(60.0, le=10_000.0, gt=0.0, description="tool-face rate bound ±")
    wob_min_n: float = Field(28.0, le=10_000.0, ge=0.0, description="soft WOB band (NMPC)")
    wob_max_n: float = Field(32.0, le=10_000.0, gt=0.0)
    w_wob_band: float = Field(
        100.0, le=1.0e6, ge=0.0, description="penalty on leaving the WOB band (N)"
    )
    slide_max: float = Field(1.0, gt=0.0, le=1.0, description="largest slide fraction")
    substeps: int = Field(4, ge=1, le=50, description="RK4 substeps per Ts in the prediction")
    linearise: Literal["each_step", "once"] = Field(
        "each_step", description="MPC: at the current estimate each step, or once (thesis)"
    )
    qp_solver: Literal["qrqp", "osqp", "qpoases"] = "qrqp"
    nlp_solver: Literal["sqp", "ipopt"] = Field(
        "sqp", description="NMPC: Gauss–Newton SQP with a line search (max_iter) or ipopt"
    )
    max_iter: int = Field(
        2,
        ge=1,
        le=200,
        description="NMPC SQP iterations per step (1: the real-time iteration, warm-started "
        "from the last solution shifted)",
    )
    nmpc_qp: Literal["condensed", "sparse"] = Field(
        "condensed",
        description="NMPC SQP: the QP with the state steps eliminated (dense, small) or the "
        "sparse multiple-shooting QP (qrqp)",
    )
    nmpc_qp_solver: Literal["daqp", "qpoases", "qrqp"] = Field(
        "daqp", description="NMPC: solver of the condensed QP (dense active set)"
    )
    nmpc_kernel: Literal["auto", "pure"] = Field(
        "auto",
        description="NMPC (SQP, condensed QP): auto takes the compiled kernels when numba is "
        "installed and DRILLTWIN_JIT is not 0, else the pure path (CasADi); pure always takes "
        "the pure path. The summary's controller_kernel says which ran",
    )
    time_budget_s: float | None = Field(
        None,
        gt=0.0,
        le=10.0,
        description="wall-clock budget of one solve, s; a later solve falls back to the PID. "
        "None: no wall-clock check, so a run depends only on its scenario and seed (with a "
        "budget it depends on the machine's load: set one when steering a real rig)",
    )
    wob_control: Literal["mpc", "pid"] = Field("mpc", description="who commands the HM")


class ControllerConfig(_Strict):
    """Directional controller and the simple-operation PIDs (thesis §6.5, Table 2.1)."""

    kind: Literal["pid", "mpc", "nmpc"] = "pid"
    orientation: GainsPID = GainsPID(kp=10.0, ki=5.0, kd=4.0)
    wob: GainsPID = GainsPID(kp=3.0, ki=1.0, kd=2.0)
    steering: Literal["thesis", "duty_cycle"] = Field(
        "duty_cycle",
        description="thesis: always slide towards the reference; duty_cycle: mix rotating "
        "and sliding so the mean build equals what the arc to the reference needs",
    )
    slide_cycle_m: float = Field(
        0.01, le=1.0, ge=0.0005, description="MD of one rotate/slide cycle"
    )
    rotate_rpm: float = Field(
        60.0, le=10_000.0, gt=0.0, description="TD speed in the rotating part"
    )
    td_slide_limit_rpm: float = Field(
        60.0, le=10_000.0, gt=0.0, description="TD limit while sliding (±)"
    )
    lookahead_m: float = Field(0.03, le=1.0, gt=0.0)
    reference_period_s: float = Field(
        0.5,
        le=60.0,
        ge=0.01,
        description="how often the reference point and the steering demand are recomputed "
        "(the bit moves ~0.6 mm in 0.5 s); the tool-face loop runs every tick",
    )
    target_aim: bool = Field(
        True, description="aim at the next target when it is near instead of the path"
    )
    mpc: MPCConfig = MPCConfig()


class EstimatorConfig(_Strict):
    """EKF (thesis §6.6, §8.5; SPEC §8). It steps at the scenario's dt_s."""

    backend: Literal["filterpy", "casadi"] = Field(
        "casadi",
        description="filterpy's ExtendedKalmanFilter, or the same equations as one compiled "
        "CasADi function (several times faster; tested to agree)",
    )
    tuning: Literal["noise_model", "manual"] = Field(
        "noise_model",
        description="noise_model: P0, Q and R from the scenario's noise section (sensors, "
        "process noise, biases); manual: the thesis's hand tuning below (p0, q_*, r_angle)",
    )
    hole_direction: Literal["attitude", "bit_motion"] = Field(
        "attitude",
        description="hole direction at the bit for guidance and steering: the bit direction "
        "of the filter's attitude, or the estimated bit's recent motion (before)",
    )
    estimate_bias: bool = Field(True, description="augment with accelerometer-bias states")
    estimate_mag_bias: bool = Field(
        True, description="augment with the roll (magnetometer) bias state (noise_model)"
    )
    p0_pos_m: float = Field(
        1e-4,
        le=1.0,
        gt=0.0,
        description="noise_model: initial position std (the start is the origin)",
    )
    p0_tilt_rad: float = Field(0.01, le=3.2, gt=0.0, description="noise_model: initial θ, ψ std")
    p0_roll_rad: float = Field(0.5, le=10.0, gt=0.0, description="noise_model: initial roll std")
    q_floor_per_s: float = Field(
        1e-12, le=1.0, ge=0.0, description="noise_model: process-noise floor (units²/s), every step"
    )
    r_floor_rad: float = Field(
        1e-4, le=1.0, gt=0.0, description="noise_model: angle-measurement std floor (resolution)"
    )
    p0: float = Field(0.003, le=100.0, gt=0.0, description="manual: initial covariance, each state")
    q_angle: float = Field(
        1e-7, le=1.0, ge=0.0, description="manual: process covariance per step, angles"
    )
    q_pos: float = Field(
        1e-9, le=1.0, ge=0.0, description="manual: process covariance per step, position"
    )
    r_angle: float = Field(
        1e-4, le=100.0, gt=0.0, description="manual: measurement covariance, angles"
    )
    q_bias: float = Field(
        1e-12, le=1.0, ge=0.0, description="manual: bias process covariance per step"
    )
    p0_bias: float = Field(0.01, le=100.0, gt=0.0, description="manual: initial bias covariance")


class HitConfig(_Strict):
    """Radii for the probability that the bit passes within r of each target (SPEC §9–10)."""

    scoring_radius_m: float = Field(
        0.75 * INCH_M,
        le=1.0,
        gt=0.0,
        description="the bit's radius (1.5 in bit): within it the target lies inside the hole",
    )
    user_radius_m: float = Field(0.01, le=1.0, gt=0.0, description="a second radius the user sets")


class PathConfig(_Strict):
    method: Literal["spline", "circle", "nmpc"] = "spline"
    samples: int = Field(501, le=5000, ge=10)
    k_s: float = Field(
        1.0, le=100.0, gt=0.0, description="circle: scale of DLS → bent angle (eq. 6.30)"
    )
    set_bent_angle_from_circle: bool = False
    vertical_start: bool = True
    nmpc_step_m: float = Field(0.02, le=1.0, ge=0.001, description="nmpc: TVD grid of the plan")
    nmpc_slide_max: float = Field(
        0.85, gt=0.0, le=1.0, description="nmpc: slide share the plan may use (margin to steer)"
    )


class Event(_Strict):
    """A rig-floor action injected into a run, at a time or at a bit depth."""

    action: Literal["jam", "solver_failure"]
    at_time_s: float | None = Field(None, le=1.0e6, ge=0.0)
    at_depth_m: float | None = Field(None, le=MAX_DEPTH_M, ge=0.0, description="bit TVD in {I}")
    duration_s: float | None = Field(None, le=1.0e5, gt=0.0)

    @model_validator(mode="after")
    def _one_trigger(self) -> Event:
        if (self.at_time_s is None) == (self.at_depth_m is None):
            raise ValueError("give exactly one of at_time_s or at_depth_m")
        return self


class DrillStringConfig(_Strict):
    """The drill pipe and its limits (thesis §3.3–3.4; SPEC §11). Defaults: the Drillbotics pipe,
    6061-T6 aluminium, OD 3/8 in, wall 0.049 in; the thesis's safety radius 1.32 m.

    The supervisor trips on WOB above the buckling limit and TD torque above the twist-off
    limit at the estimated bit's horizontal displacement; the planner warns on a path or a BHA
    that bends tighter than `min_radius_m`; the rig floor warns at `alarm_fraction` of a limit.
    """

    material: Literal["6061-T6", "316"] = Field(
        "6061-T6", description="6061-T6 aluminium or 316 stainless steel (handbook E, σ_ys)"
    )
    od_m: float = Field(0.375 * INCH_M, ge=0.002, le=0.1, description="pipe outer diameter")
    wall_m: float = Field(0.049 * INCH_M, gt=0.0, le=0.02, description="pipe wall thickness")
    free_length_m: float = Field(
        1.0, gt=0.0, le=10.0, description="unsupported pipe length for buckling (eq. 3.5)"
    )
    k_factor: float = Field(
        1.0,
        ge=0.5,
        le=2.1,
        description="effective length factor (Table 3.1): 1 pinned-pinned, 0.9 fixed-fixed "
        "or fixed-pinned, 2.1 fixed-free",
    )
    buckling_safety_factor: float = Field(
        1.0, ge=1.0, le=10.0, description="WOB limit = buckling load / this"
    )
    twist_off_safety_factor: float = Field(
        1.0, ge=1.0, le=10.0, description="torque limit = twist-off torque / this"
    )
    design_pressure_bar: float = Field(
        100.0, ge=0.0, le=1000.0, description="internal pressure of the twist-off limit"
    )
    design_wob_n: float = Field(
        500.0, ge=0.0, le=5000.0, description="WOB of the twist-off limit (Table 3.3: 500 N)"
    )
    min_radius_m: float = Field(
        1.32,
        gt=0.0,
        le=100.0,
        description="smallest radius of curvature the pipe may be bent to (the thesis's "
        "safety value for 6061-T6; its elastic limit is 1.19 m)",
    )
    build_tvd_m: float | None = Field(
        None,
        gt=0.0,
        le=10.0,
        description="TVD over which the well builds its horizontal displacement (twist-off "
        "by displacement, Table 3.3; the thesis: 20 in); null: pilot bottom to the last target",
    )
    curvature_course_m: float = Field(
        DEFAULT_SURVEY_INTERVAL_M,
        gt=0.0,
        le=1.0,
        description="course length over which the planner measures a path's curvature "
        "(as surveys 2.5 cm apart would see it)",
    )
    alarm_fraction: float = Field(
        0.8, gt=0.0, lt=1.0, description="rig-floor warning above this share of a limit"
    )

    @model_validator(mode="after")
    def _pipe(self) -> DrillStringConfig:
        if self.wall_m >= self.od_m / 2.0:
            raise ValueError(
                f"wall_m {self.wall_m:.4g} m must be less than half od_m ({self.od_m / 2:.4g} m)"
            )
        elastic = min_radius_of_curvature(MATERIALS[self.material], self.pipe())
        if self.min_radius_m < elastic:
            raise ValueError(
                f"min_radius_m {self.min_radius_m:.3g} m is below the elastic limit "
                f"{elastic:.3g} m of this {self.material} pipe: give at least that"
            )
        return self

    def pipe(self) -> PipeGeometry:
        return PipeGeometry(od_m=self.od_m, wall_m=self.wall_m)

    def limits(self, build_tvd_m: float = BUILD_TVD_M) -> DrillStringLimits:
        """The typed limits of this pipe; `build_tvd_m` is used when the field is null."""
        return DrillStringLimits(
            material=MATERIALS[self.material],
            pipe=self.pipe(),
            min_radius_safe_m=self.min_radius_m,
            unsupported_length_m=self.free_length_m,
            k_factor=self.k_factor,
            design_pressure_pa=self.design_pressure_bar * BAR_PA,
            design_wob_n=self.design_wob_n,
            build_tvd_m=self.build_tvd_m if self.build_tvd_m is not None else build_tvd_m,
            buckling_safety_factor=self.buckling_safety_factor,
            twist_off_safety_factor=self.twist_off_safety_factor,
        )


class EnvelopeConfig(_Strict):
    """Drillbotics starting-plan limits (SPEC §12–13)."""

    max_inclination_deg: float = Field(30.0, ge=0.0, le=90.0)
    max_azimuth_change_deg: float = Field(15.0, ge=0.0, le=360.0)
    max_displacement_m: float = Field(10 * INCH_M, ge=0.0, le=MAX_HORIZONTAL_M)
    enforce: bool = True


class ShadowConfig(_Strict):
    """Shadow mode (`sim_core.shadow`): the model predicts alongside the rig from the commands it
    acts on; residuals (measured − predicted) past a threshold raise "model mismatch or sensor
    fault". Defaults from healthy S3 runs with full noise (README "Mirror a rig")."""

    enabled: bool = Field(True, description="run the shadow model (not in headless runs)")
    horizon_s: float = Field(
        10.0, ge=0.5, le=3600.0, description="re-anchor the model to the measurements every, s"
    )
    window_s: float = Field(
        1.0, ge=0.1, le=60.0, description="the alarm reads the residual's mean over this, s"
    )
    persist_s: float = Field(
        0.5, ge=0.0, le=60.0, description="mean past its threshold this long → alarm, s"
    )
    wob_threshold_n: float = Field(15.0, gt=0.0, le=1.0e6, description="WOB residual, N")
    inc_threshold_deg: float = Field(1.5, gt=0.0, le=180.0, description="inclination residual, °")
    az_threshold_deg: float = Field(
        1.5,
        gt=0.0,
        le=180.0,
        description="azimuth residual × sin(inclination) (the axis's sideways error), °",
    )
    az_min_inc_deg: float = Field(
        5.0, ge=0.0, le=90.0, description="the azimuth residual is alarmed above this inclination"
    )
    depth_threshold_m: float = Field(
        0.005, gt=0.0, le=100.0, description="string-position (depth) residual, m"
    )


class Scenario(_Strict):
    """One run of the twin, fully defined (reproducible from this and the seed)."""

    name: str = Field("unnamed", min_length=1, max_length=MAX_NAME_CHARS)
    description: str = Field("", max_length=MAX_DESCRIPTION_CHARS)
    seed: int = Field(0, ge=0, le=MAX_SEED, description="seeds every random source")
    dt_s: float = Field(0.1, ge=0.01, le=1.0, description="simulation step, s")
    max_sim_time_s: float = Field(4000.0, gt=0.0, le=100_000.0, description="s")
    targets: list[list[float]] = Field(
        ...,
        max_length=MAX_TARGETS,
        description=f"[[x, y, z], …] in {{I}}, metres (at most {MAX_TARGETS})",
    )
    bha: BHAConfig = BHAConfig()
    rig: RigConfig = RigConfig()
    rop: ROPConfig = ROPConfig()
    noise: NoiseConfig = NoiseConfig()
    operation: OperationConfig = OperationConfig()
    controller: ControllerConfig = ControllerConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    path: PathConfig = PathConfig()
    hit: HitConfig = HitConfig()
    events: list[Event] = Field(default_factory=list, max_length=MAX_EVENTS)
    envelope: EnvelopeConfig = EnvelopeConfig()
    drillstring: DrillStringConfig = DrillStringConfig()
    shadow: ShadowConfig = ShadowConfig()

    @field_validator("targets")
    @classmethod
    def _targets_shape(cls, v: list[list[float]]) -> list[list[float]]:
        if not v:
            raise ValueError("at least one target is needed")
        for i, t in enumerate(v, start=1):
            if len(t) != 3:
                raise ValueError(f"target {i} must be [x, y, z] (got {len(t)} numbers)")
            if not all(math.isfinite(c) for c in t):
                raise ValueError(f"target {i} has a non-finite coordinate")
            if max(abs(t[0]), abs(t[1])) > MAX_HORIZONTAL_M:
                raise ValueError(f"target {i}: x and y must be within ±{MAX_HORIZONTAL_M:g} m")
            if not 0.0 < t[2] <= MAX_DEPTH_M:
                raise ValueError(f"target {i}: z (depth) must be in (0, {MAX_DEPTH_M:g}] m")
        zs = [t[2] for t in v]
        if any(b <= a for a, b in zip(zs, zs[1:], strict=False)):
            raise ValueError("targets must be in order of increasing depth z")
        return v

    @model_validator(mode="after")
    def _envelope(self) -> Scenario:
        problems = envelope_problems(self.targets, self.operation.pilot_depth_m, self.envelope)
        if problems and self.envelope.enforce:
            raise ValueError("targets outside the competition envelope: " + "; ".join(problems))
        return self


def drillstring_limits(sc: Scenario) -> DrillStringLimits:
    """The scenario's drill-string limits; the build runs from the pilot bottom to the last
    target unless `drillstring.build_tvd_m` is given."""
    build = float(sc.targets[-1][2]) - sc.operation.pilot_depth_m
    return sc.drillstring.limits(build_tvd_m=build)


def envelope_problems(
    targets: list[list[float]], pilot_depth_m: float, env: EnvelopeConfig
) -> list[str]:
    """Ways the targets break the Drillbotics starting-plan limits (empty list: inside).

    Targets are numbered from 1, as the rig floor and the report number them."""
    out: list[str] = []
    for i, (x, y, z) in enumerate(targets, start=1):
        disp = math.hypot(x, y)
        if disp > env.max_displacement_m + 1e-9:
            out.append(
                f"target {i}: horizontal displacement {disp:.3f} m > {env.max_displacement_m:.3f} m"
            )
        if z <= pilot_depth_m:
            out.append(
                f"target {i}: depth {z:.3f} m is not below the pilot hole {pilot_depth_m:.4f} m"
            )
    prev = [0.0, 0.0, pilot_depth_m]
    for i, t in enumerate(targets, start=1):
        dx, dy, dz = (t[0] - prev[0], t[1] - prev[1], t[2] - prev[2])
        if dz > 0:
            inc = math.degrees(math.atan2(math.hypot(dx, dy), dz))
            if inc > env.max_inclination_deg + 1e-9:
                out.append(
                    f"target {i}: needs {inc:.1f}° inclination > {env.max_inclination_deg:.0f}°"
                )
        prev = t
    # Azimuth change as the thesis measures it (§8.4.2, "14°" for S3): the spread of the
    # targets' bearings from the well centre, for targets displaced more than 1 cm.
    bearings = [math.degrees(math.atan2(y, x)) for x, y, _ in targets if math.hypot(x, y) > 0.01]
    if len(bearings) >= 2:
        ref = bearings[0]
        rel = [((b - ref + 180.0) % 360.0) - 180.0 for b in bearings]
        span = max(rel) - min(rel)
        if span > env.max_azimuth_change_deg + 1e-9:
            out.append(
                f"targets need {span:.1f}° azimuth change > {env.max_azimuth_change_deg:.0f}°"
            )
    return out


class ScenarioError(Exception):
    """A scenario that cannot be loaded; the message names the file and the field."""


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario YAML file; raise ScenarioError with a readable message."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(f"scenario file not found: {p}")
    if p.is_dir():
        raise ScenarioError(f"{p}: is a directory, not a scenario file")
    try:
        size = p.stat().st_size
        if size > MAX_SCENARIO_FILE_BYTES:
            raise ScenarioError(
                f"{p}: {size:,} bytes is too large for a scenario file "
                f"(at most {MAX_SCENARIO_FILE_BYTES:,})"
            )
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{p}: is not UTF-8 text (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})"
        ) from None
    return scenario_from_yaml(text, source=str(p))


def parse_yaml(text: str, source: str = "yaml") -> dict:
    """A scenario document's YAML text → a plain mapping (ScenarioError for anything else).

    Deep nesting and alias bombs are refused with a message, never a RecursionError or a hang."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{source}: not valid YAML: {exc}") from None
    except RecursionError:
        raise ScenarioError(
            f"{source}: nested too deeply (a scenario nests at most {MAX_NESTING} levels)"
        ) from None
    check_size(data, source)
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: the top level must be a mapping of fields")
    return data


def check_size(data: object, source: str = "scenario") -> None:
    """Raise ScenarioError when `data` nests deeper than MAX_NESTING or holds more than
    MAX_NODES values (counted through shared references, so an alias bomb stops early)."""
    count = 0
    stack: list[tuple[object, int]] = [(data, 1)]
    while stack:
        v, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise ScenarioError(f"{source}: too large (more than {MAX_NODES:,} values)")
        if isinstance(v, dict | list | tuple):
            if depth > MAX_NESTING:
                raise ScenarioError(
                    f"{source}: nested too deeply (a scenario nests at most {MAX_NESTING} levels)"
                )
            items = v.values() if isinstance(v, dict) else v
            stack.extend((x, depth + 1) for x in items)


def scenario_from_yaml(text: str, source: str = "yaml") -> Scenario:
    """Validate a scenario given as YAML text; raise ScenarioError naming each bad field."""
    return scenario_from_dict(parse_yaml(text, source), source=source)


def scenario_from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Validate a plain dict as a Scenario; raise ScenarioError naming each bad field."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: the top level must be a mapping of fields")
    check_size(data, source)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: " + format_validation_error(exc)) from None
    except RecursionError:
        raise ScenarioError(f"{source}: nested too deeply") from None


def updated_scenario(sc: Scenario, update: dict, source: str = "scenario") -> Scenario:
    """`sc` with the fields in `update` merged in (nested mappings merge), validated again
    (`model_copy(update=...)` would skip the validation)."""
    return scenario_from_dict(_deep_merge(sc.model_dump(), update), source=source)


def _deep_merge(base: dict, update: dict) -> dict:
    out = dict(base)
    for k, v in update.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _where(loc: tuple) -> str:
    """A pydantic error location as a user reads it; targets numbered from 1."""
    if not loc:
        return ""
    if loc[0] == "targets" and len(loc) >= 2 and isinstance(loc[1], int):
        out = f"targets: target {loc[1] + 1}"
        if len(loc) >= 3 and isinstance(loc[2], int) and loc[2] < 3:
            out += f" {'xyz'[loc[2]]}"
        return out
    return ".".join(str(x) for x in loc)


def format_validation_error(exc: ValidationError) -> str:
    """One line per problem: `field.path: message` (a whole-scenario rule names its field)."""
    lines = []
    for err in exc.errors():
        msg = err["msg"].removeprefix("Value error, ")
        where = _where(tuple(err["loc"]))
        if not where and msg.startswith("targets"):
            where = "targets"
        lines.append(f"{where}: {msg}" if where else msg)
    return "; ".join(lines)
