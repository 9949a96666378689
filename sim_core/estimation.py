"""State estimation: an EKF on the one model, with the IMU's biases as states (SPEC §8).

States (N_STATES = 10, frame {Ic}, SI):
    [x_c, y_c, z_c]          bit position (m)
    [φ, θ, ψ]                BHA roll, pitch, yaw (rad)
    [b_ax, b_ay, b_az]       body-frame accelerometer bias (g units)
    b_φ                      roll (magnetometer) bias (rad)
Inputs: ω_td (measured TD speed, RPM), ROP (from the hoisting encoder and the load cell), the WOB
of the step (for the extra build) and the model parameters (a CasADi input: a bent-sub change
reaches the filter through `ParamStore` without rebuilding anything).

EKF (thesis §6.6, eq. 6.49; filterpy's ExtendedKalmanFilter):
    predict  x̄ = x̂ + h·f(x̂, u)                     forward Euler of `model.derivative`
             P̄ = F·P·Fᵀ + Q,   F = I + h·∂f/∂x      (Jacobian by CasADi from the same model)
    measure  z = [φ_m, θ_m, ψ_m] = [φ + b_φ, gravity_tilt_angles(φ, θ, ψ, b_a)]
             (the thesis-mode IMU's own expression, `sensors.gravity_tilt_angles`)
             S = H·P̄·Hᵀ + R,  K = P̄·Hᵀ·S⁻¹,  x̂ = x̄ + K·wrap(z − h(x̄)),
             P̂ = (I − K·H)·P̄·(I − K·H)ᵀ + K·R·Kᵀ      (Joseph form, as filterpy)

Where each bias becomes observable:
- b_ay, b_az: rolling the BHA (the rotated pilot hole) turns a body-fixed bias in the gravity
  reading, while the hole direction stays put.
- b_ax lies along the BHA axis: it scales the measured tilt by ≈ 1/(1 + b_ax) and is seen once
  the hole builds, against the build the model predicts from the BHA's DLS and the ROP.
- b_φ: the measured roll is φ + b_φ. Sliding builds towards the true tool face φ (θ̇ ∝ cos φ,
  ψ̇ ∝ sin φ, eq. 6.14), so the direction in which the measured tilt moves tells φ itself; the
  filter reads that through the F·P coupling, as a driller reads the gravity tool face.

Noise model (EstimatorConfig.tuning = "noise_model", the default): P0, Q and R follow from the
scenario's NoiseConfig (the sensor data sheet on a real rig), `noise_model`:
- R: roll σ² = v_mag²; the accelerometer's white noise enters like its bias, so the tilt part
  is v_acc²·H_b·H_bᵀ with H_b = ∂(θ_m, ψ_m)/∂b_a (a floor `r_floor_rad` keeps S invertible).
- Q per step while drilling: w_pos·dt on position, w_ω·dt on the Euler angles (SPEC §2: the
  plant's process noise is a spectral density and acts only while the bit drills); a tiny floor
  `q_floor_per_s`·dt otherwise. The biases are constants (Q = 0).
- P0: the start position is known (the origin is where the bit tags the rock); the attitude from
  `p0_tilt_rad`, `p0_roll_rad`; each bias from its magnitude in the noise model (0: no bias, the
  state stays 0).
"manual" keeps the thesis's hand tuning (P0 = p0·I, Q = q_pos/q_angle every step, R = r_angle·I,
bias states b_ay, b_az only): the filter before this noise model, kept to compare against.

Position is not observable from orientation alone; its covariance grows (thesis §8.5.1).

Depth and ROP (SPEC §8 "beyond"): while the bit is in contact with the rock the bit's measured
depth is the hoisting-motor position less the spring compression, md = p_hm − P_wob/K_wc; the
hole depth is the running maximum of that, and ROP its rate. Contact (WOB above a few load-cell
noise σ) rather than "on bottom" (WOB above the supervisor's 10 N) counts every millimetre as it
is drilled, including while the WOB builds or decays around a survey.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from sim_core import _ekf_kernel, kernels
from sim_core.backend import CASADI, BufferedFunction
from sim_core.config import EstimatorConfig, NoiseConfig
from sim_core.frames import R_I_IC, wrap_to_pi
from sim_core.model import ModelParams, ParamStore, derivative
from sim_core.sensors import Measurement, gravity_tilt_angles
from sim_core.sym3 import SignedPermutationCongruence, sym3_parts_of_rows

N_STATES = 10
STATE_NAMES = ("x_c", "y_c", "z_c", "phi", "theta", "psi", "b_ax", "b_ay", "b_az", "b_phi")
POS, ATT, ACC_BIAS, MAG_BIAS = slice(0, 3), slice(3, 6), slice(6, 9), 9
_PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(ModelParams))


@dataclass
class Estimate:
    """What the rig knows: position/orientation in {Ic}, biases, depth and ROP, covariance."""

    x: np.ndarray  # [x_c, y_c, z_c, φ, θ, ψ]
    wob_n: float
    bias: np.ndarray  # [b_ay, b_az] (g units), as shown on the page
    p_diag: np.ndarray
    md_m: float  # hole depth (measured depth) from the encoder and load cell
    bit_md_m: float  # where the bit is now (off bottom: above the hole bottom)
    rop_m_s: float  # filtered ROP for the supervisor
    on_bottom: bool
    p: np.ndarray | None = field(default=None, repr=False)  # full covariance, STATE_NAMES order
    acc_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [b_ax, b_ay, b_az]
    mag_bias_rad: float = 0.0  # b_φ

    @property
    def pos_cov_i(self) -> np.ndarray:
        """Covariance (3×3, m²) of the bit position in {I}."""
        p = np.diag(self.p_diag[0:3]) if self.p is None else self.p[POS, POS]
        return R_I_IC @ p @ R_I_IC.T

    @property
    def pos_cov_i_parts(self) -> np.ndarray:
        """`sym3_parts(self.pos_cov_i)` (xx, yy, zz, xy, xz, yz, m²): the same numbers, read
        off the covariance's entries rather than by two matrix products (the Frame's)."""
        p = np.diag(self.p_diag[0:3]) if self.p is None else self.p[POS, POS]
        return _POS_TO_I.parts(p)

    @property
    def euler_cov_parts(self) -> np.ndarray | None:
        """(xx, yy, zz, xy, xz, yz) of the roll, pitch, yaw covariance (rad²); None without the
        full covariance."""
        return None if self.p is None else sym3_parts_of_rows(self.p[ATT, ATT].tolist())


_POS_TO_I = SignedPermutationCongruence(R_I_IC)  # {Ic} → {I}, a signed permutation


# ----------------------------------------------------------------------------- depth
class DepthTracker:
    """Hole depth and ROP from the hoisting encoder and the load cell (SPEC §8)."""

    def __init__(self, k_wc_n_m: float, on_bottom_wob_n: float, contact_wob_n: float = 0.0):
        self.k = k_wc_n_m
        self.on_bottom_wob = on_bottom_wob_n
        self.contact_wob = contact_wob_n
        self.tau = 1.0  # s, first-order filter of the ROP shown to the supervisor
        self.reset()

    def reset(self) -> None:
        self.md = 0.0
        self.rop_filtered = 0.0
        self.started = False

    def update(self, m: Measurement, dt: float) -> tuple[float, float, float, bool]:
        """→ (increment of hole depth this step, filtered ROP, bit MD, on bottom)."""
        bit_md = m.hm_pos_m - max(0.0, m.wob_n) / self.k
        on_bottom = m.wob_n > self.on_bottom_wob
        inc = 0.0
        if m.wob_n > self.contact_wob:
            if not self.started:
                self.started = True
                self.md = max(self.md, bit_md)
            elif bit_md > self.md:
                inc = bit_md - self.md
                self.md = bit_md
        a = dt / (self.tau + dt)
        self.rop_filtered += a * (inc / dt - self.rop_filtered)
        return inc, self.rop_filtered, bit_md, on_bottom


# ----------------------------------------------------------------------------- noise model
@dataclass(frozen=True)
class NoiseModel:
    """The filter's statistics: P0 and Q diagonals (per step of dt), and R's three numbers.

    R = diag(r_roll, r_tilt, r_tilt) + r_acc·H_b·H_bᵀ, H_b = ∂(θ_m, ψ_m)/∂b_a (rad²).
    """

    p0: np.ndarray
    q_drilling: np.ndarray
    q_idle: np.ndarray
    r: np.ndarray  # [r_roll, r_tilt, r_acc]


def noise_model(cfg: EstimatorConfig, noise: NoiseConfig, dt: float) -> NoiseModel:
    """P0, Q and R of the filter from the scenario's noise model (or the manual tuning)."""
    if cfg.tuning == "manual":
        p0 = np.zeros(N_STATES)
        p0[0:6] = cfg.p0
        q = np.zeros(N_STATES)
        q[POS], q[ATT] = cfg.q_pos, cfg.q_angle
        if cfg.estimate_bias:
            p0[7:9], q[7:9] = cfg.p0_bias, cfg.q_bias
        return NoiseModel(p0, q, q.copy(), np.array([cfg.r_angle, cfg.r_angle, 0.0]))
    floor = cfg.q_floor_per_s * dt
    q_idle = np.zeros(N_STATES)
    q_idle[0:6] = floor
    q = q_idle.copy()
    q[POS] = noise.w_pos * dt + floor
    q[ATT] = noise.w_omega * dt + floor
    p0 = np.zeros(N_STATES)
    p0[POS] = cfg.p0_pos_m**2
    p0[3] = cfg.p0_roll_rad**2
    p0[4:6] = cfg.p0_tilt_rad**2
    physical = noise.imu_mode == "physical"
    if cfg.estimate_bias:
        p0[ACC_BIAS] = noise.acc_bias**2
    if cfg.estimate_mag_bias:
        # physical mode: a per-axis magnetometer bias b turns the roll by up to b over the
        # horizontal field cos(dip) (unit total field)
        scale = 1.0 / math.cos(math.radians(noise.magnetic_dip_deg)) if physical else 1.0
        p0[MAG_BIAS] = (noise.mag_bias * scale) ** 2
    r_floor = cfg.r_floor_rad**2
    if physical:
        r_roll = r_floor + (noise.mag_noise / math.cos(math.radians(noise.magnetic_dip_deg))) ** 2
    else:
        r_roll = r_floor + noise.mag_noise**2
    return NoiseModel(p0, q, q_idle, np.array([r_roll, r_floor, noise.acc_noise**2]))


def measurement_covariance(r: np.ndarray, hx: np.ndarray, ops=np):
    """R (3×3) from [r_roll, r_tilt, r_acc] and the measurement Jacobian `hx` (3×N_STATES)."""
    hb = hx[:, ACC_BIAS]
    if ops is np:
        return np.diag([r[0], r[1], r[1]]) + r[2] * (hb @ hb.T)
    return ca.diag(ca.vertcat(r[0], r[1], r[1])) + r[2] * (hb @ hb.T)


# ----------------------------------------------------------------------------- CasADi
def param_vector(params: ModelParams) -> np.ndarray:
    """The model parameters as the vector the filter's CasADi functions take."""
    return np.array([float(getattr(params, n)) for n in _PARAM_FIELDS])


def _param_symbols() -> tuple[ModelParams, ca.SX]:
    pv = ca.SX.sym("params", len(_PARAM_FIELDS))
    return ModelParams(**{n: pv[i] for i, n in enumerate(_PARAM_FIELDS)}), pv


def measurement_function(x, ops=CASADI):
    """h(x) = [φ + b_φ, θ_m, ψ_m] of the thesis-mode IMU for the filter's state `x`."""
    th_m, ps_m = gravity_tilt_angles(x[3], x[4], x[5], [x[6], x[7], x[8]], ops)
    return x[3] + x[9], th_m, ps_m


def _ekf_symbols(dt):
    """Symbols of one EKF step built from the model: inputs and (x̄, F, h(x̄), H(x̄)); `dt`
    (s) a number, or a CasADi symbol for a step that takes it as an input."""
    xs = ca.SX.sym("x", N_STATES)
    td = ca.SX.sym("td_rpm")
    rop = ca.SX.sym("rop")
    wob = ca.SX.sym("wob")
    params, pv = _param_symbols()
    x7 = ca.vertcat(xs[0:6], wob)
    f6 = derivative(x7, [td, 0.0], params, rop)[0:6]
    x_next = xs + dt * ca.vertcat(f6, ca.SX.zeros(N_STATES - 6))
    fx = ca.jacobian(x_next, xs)
    xp = ca.SX.sym("xp", N_STATES)
    h = ca.vertcat(*measurement_function(xp))
    hx = ca.jacobian(h, xp)
    h_next = ca.substitute(h, xp, x_next)
    hx_next = ca.substitute(hx, xp, x_next)
    return [xs, td, rop, wob, pv], [x_next, fx, h_next, hx_next]


def _build_model(dt: float) -> ca.Function:
    """(x̂, ω_td, ROP, WOB, params) → (x̄, F, h(x̄), H(x̄)), for the filterpy back end."""
    ins, outs = _ekf_symbols(dt)
    return ca.Function("ekf_model", ins, outs)


def _full_step_symbols(dt):
    """Inputs and outputs (x̂, P̂) of the whole EKF step:

    P̄ = F·P·Fᵀ + Q,   S = H·P̄·Hᵀ + R,   K = P̄·Hᵀ·S⁻¹,   y = wrap(z − h(x̄))
    x̂ = x̄ + K·y,      P̂ = (I − K·H)·P̄·(I − K·H)ᵀ + K·R·Kᵀ   (Joseph form, as filterpy)
    """
    ins, (x_next, fx, h, hx) = _ekf_symbols(dt)
    p = ca.SX.sym("P", N_STATES, N_STATES)
    q = ca.SX.sym("q", N_STATES)
    r3 = ca.SX.sym("r", 3)
    z = ca.SX.sym("z", 3)
    r = measurement_covariance(r3, hx, CASADI)
    p_bar = fx @ p @ fx.T + ca.diag(q)
    s = hx @ p_bar @ hx.T + r
    k = ca.solve(s.T, (p_bar @ hx.T).T).T
    e = z - h
    y = ca.atan2(ca.sin(e), ca.cos(e))
    ikh = ca.SX.eye(N_STATES) - k @ hx
    x_post = x_next + k @ y
    p_post = ikh @ p_bar @ ikh.T + k @ r @ k.T
    return [*ins, p, q, r3, z], [x_post, p_post]


def _build_full_step(dt: float) -> ca.Function:
    """The whole EKF step as one CasADi function (the "casadi" back end, `_full_step_symbols`)."""
    ins, outs = _full_step_symbols(dt)
    return ca.Function("ekf_step", ins, outs)


def ekf_step_source() -> str:
    """The generated source of the whole EKF step (the text of `sim_core/_ekf_kernel.py`), the
    graph of `_build_full_step` with dt as an input: `ekf_step(x, u, pv, p, q, r, z, x_out,
    p_out)` with x (10,), u = [ω_td RPM, ROP m/s, WOB N, dt s], pv = `param_vector(params)`,
    p (100,) the covariance in column-major order, q (10,) Q's diagonal, r = [r_roll, r_tilt,
    r_acc], z (3,) the IMU angles (rad); writes x̂ into x_out (10,) and P̂ into p_out (100,),
    column-major."""
    dt = ca.SX.sym("dt")
    (x, td, rop, wob, pv, p, q, r3, z), (x_post, p_post) = _full_step_symbols(dt)
    u = ca.SX.sym("u", 4)
    p_flat = ca.SX.sym("p", N_STATES * N_STATES)
    fn = ca.Function("ekf_step", [x, td, rop, wob, dt, pv, p, q, r3, z], [x_post, p_post])
    outs = fn.call([x, u[0], u[1], u[2], u[3], pv, ca.reshape(p_flat, p.shape), q, r3, z])
    flat = ca.Function(
        "ekf_flat",
        [x, u, pv, p_flat, q, r3, z],
        [ca.densify(outs[0]), ca.densify(ca.vec(outs[1]))],
    )
    head = (
        '"""Generated by `python -m sim_core.estimation` from `model.derivative` and the IMU\'s\n'
        "measurement function: do not edit (a test checks that this is what the model "
        'generates)."""\n\nimport math  # noqa: F401\n\n\n'
    )
    return head + kernels.python_source(flat, "ekf_step")


def ekf_kernel() -> Callable | None:
    """The numba-compiled EKF step (`ekf_step_source`), or None when numba is unavailable or
    switched off (`DRILLTWIN_JIT=0`): the filter then calls the CasADi function (pure path)."""
    return kernels.jitted("ekf", _ekf_kernel.ekf_step)


@dataclass
class FilterState:
    """The filter's mean and covariance (the "casadi" back end's; filterpy's own object has the
    same `x` and `P`)."""

    x: np.ndarray
    P: np.ndarray  # noqa: N815 (filterpy's name)


_FUNCTIONS: dict[tuple[str, float], ca.Function] = {}


def _functions(kind: str, dt: float) -> BufferedFunction:
    """A filter's own buffered call of its CasADi function ("model" or "step"); the symbolic
    function is built once per (kind, dt) in a process.

    It takes the model parameters as an input, so no parameter change ever rebuilds it. Each
    filter has its own buffers (a buffer's outputs are overwritten by its next call, and two
    twins may step on two threads).
    """
    key = (kind, dt)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build_model(dt) if kind == "model" else _build_full_step(dt)
    return BufferedFunction(_FUNCTIONS[key])


def _angle_residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    r = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return wrap_to_pi(r)


# ----------------------------------------------------------------------------- the filter
class EKFEstimator:
    """The twin's estimator; `step(measurement)` once per tick.

    `params` is the twin's `ParamStore` (read at every step) or, for a stand-alone filter, the
    parameters themselves. `noise` is the scenario's noise model (the sensors' data sheet).
    The "casadi" back end runs its step in the compiled kernel (`ekf_kernel`, the same graph,
    the same numbers) when numba is there and `fast` is True; `kernel` says which ran:
    "numba", "casadi" or "filterpy".
    """

    def __init__(
        self,
        cfg: EstimatorConfig,
        params: ModelParams | ParamStore,
        dt: float,
        on_bottom_wob_n: float,
        noise: NoiseConfig | None = None,
        fast: bool = True,
    ):
        self.cfg = cfg
        self.store = params if isinstance(params, ParamStore) else ParamStore(params)
        self.dt = dt
        self.noise_cfg = noise if noise is not None else NoiseConfig()
        self.nx = N_STATES
        self.model = noise_model(cfg, self.noise_cfg, dt)
        self._model_fn = _functions("model", dt)  # predict only, and the filterpy back end
        self._fn = self._model_fn if cfg.backend == "filterpy" else _functions("step", dt)
        self._kern = ekf_kernel() if fast and cfg.backend == "casadi" else None
        self.kernel = cfg.backend if self._kern is None else "numba"
        self._u = np.array([0.0, 0.0, 0.0, dt])
        self._pv_version = -1
        self._pv = np.zeros(len(_PARAM_FIELDS))
        contact = 3.0 * self.noise_cfg.wob_noise_n
        self.depth = DepthTracker(self.store.params.k_wc_n_m, on_bottom_wob_n, contact)
        self.reset()

    @property
    def params(self) -> ModelParams:
        return self.store.params

    def set_params(self, params: ModelParams) -> None:
        """Another BHA: the new numbers go into the store (nothing is rebuilt)."""
        if params is not self.store.params:
            self.store.set(params)

    def _param_values(self) -> np.ndarray:
        if self._pv_version != self.store.version:
            self._pv = param_vector(self.store.params)
            self._pv_version = self.store.version
        return self._pv

    def reset(self) -> None:
        if self.cfg.backend == "filterpy":
            from filterpy.kalman import ExtendedKalmanFilter  # imports scipy.stats: only here

            ekf = ExtendedKalmanFilter(dim_x=self.nx, dim_z=3)
            ekf.x = np.zeros(self.nx)
            ekf.P = np.diag(self.model.p0)
            ekf.Q = np.diag(self.model.q_idle)
        else:
            ekf = FilterState(np.zeros(self.nx), np.diag(self.model.p0))
        self.ekf = ekf
        self.depth.reset()
        self.rop = 0.0
        self.bit_md = 0.0
        self.on_bottom = False
        self.wob = 0.0
        self._wob_step = 0.0  # WOB over the step being predicted (the plant's: last tick's)

    def step(self, m: Measurement, update: bool = True) -> Estimate:
        """Predict with the tick's inputs, then update with its IMU reading (`update` False:
        predict only, e.g. while a survey station collects the readings it will average)."""
        dt = self.dt
        inc, self.rop, self.bit_md, self.on_bottom = self.depth.update(m, dt)
        ekf = self.ekf
        z = np.array([m.imu_phi, m.imu_theta, m.imu_psi])
        q = self.model.q_drilling if inc > 0.0 else self.model.q_idle
        pv = self._param_values()
        wob = self._wob_step
        self._wob_step = max(m.wob_n, 0.0)
        self.wob = m.wob_n
        if not update:
            x_next, fx, _, _ = self._model_fn(ekf.x, m.td_rpm, inc / dt, wob, pv)
            ekf.x = x_next.copy()
            ekf.P = fx @ ekf.P @ fx.T + np.diag(q)
            return self.estimate()
        if self.cfg.backend == "casadi":
            self._casadi_step(m.td_rpm, inc / dt, wob, pv, q, self.model.r, z)
            return self.estimate()
        # P̄ = F P Fᵀ + Q, x̄ = x̂ + h f(x̂, u)
        x_next, fx, h, hx = (a.copy() for a in self._fn(ekf.x, m.td_rpm, inc / dt, wob, pv))
        ekf.Q = np.diag(q)
        ekf.x = x_next
        ekf.P = fx @ ekf.P @ fx.T + ekf.Q
        ekf.R = measurement_covariance(self.model.r, hx)
        # keep the roll state next to the measured roll (the rig's roll is unwrapped)
        ekf.update(z, HJacobian=lambda _x: hx, Hx=lambda _x: h, residual=_angle_residual)
        return self.estimate()

    def _casadi_step(
        self,
        td_rpm: float,
        rop_m_s: float,
        wob_n: float,
        pv: np.ndarray,
        q: np.ndarray,
        r: np.ndarray,
        z: np.ndarray,
    ) -> None:
        """x̂, P̂ of one whole step (`_full_step_symbols`): the compiled kernel, or the CasADi
        function (the same graph)."""
        ekf = self.ekf
        if self._kern is None:
            x_post, p_post = self._fn(ekf.x, td_rpm, rop_m_s, wob_n, pv, ekf.P, q, r, z)
            ekf.x = x_post.copy()
            ekf.P = p_post.copy()
            return
        u = self._u
        u[0], u[1], u[2] = td_rpm, rop_m_s, wob_n
        x_out, p_out = np.empty(N_STATES), np.empty(N_STATES * N_STATES)
        self._kern(ekf.x, u, pv, ekf.P.ravel(order="F"), q, r, z, x_out, p_out)
        ekf.x = x_out
        ekf.P = p_out.reshape((N_STATES, N_STATES), order="F")

    def station_update(self, z_mean: np.ndarray, n_samples: int) -> Estimate:
        """Update with a survey station: the mean (φ_m, θ_m, ψ_m) of `n_samples` IMU readings
        taken at rest, as one measurement with the covariance of that mean, R/N.

        The filter must not also have used those readings (`step(m, update=False)` over the
        window): a station then carries their information once, as N updates at rest would.
        """
        ekf = self.ekf
        pv = self._param_values()
        z = np.asarray(z_mean, dtype=float)
        r = self.model.r / max(int(n_samples), 1)
        zero_q = np.zeros(self.nx)
        if self.cfg.backend == "casadi":
            self._casadi_step(0.0, 0.0, self._wob_step, pv, zero_q, r, z)
            return self.estimate()
        _, _, h, hx = (a.copy() for a in self._fn(ekf.x, 0.0, 0.0, self._wob_step, pv))
        ekf.R = measurement_covariance(r, hx)
        ekf.update(z, HJacobian=lambda _x: hx, Hx=lambda _x: h, residual=_angle_residual)
        return self.estimate()

    def estimate(self) -> Estimate:
        """The estimate now. Its arrays are views of the filter's mean and covariance, which
        every step replaces (never writes into), so an estimate stays as it was taken: do not
        modify them."""
        x, p = self.ekf.x, self.ekf.P
        return Estimate(
            x=x[0:6],
            wob_n=self.wob,
            bias=x[7:9],
            p_diag=p.diagonal(),
            md_m=self.depth.md,
            bit_md_m=self.bit_md,
            rop_m_s=self.rop,
            on_bottom=self.on_bottom,
            p=p,
            acc_bias=x[ACC_BIAS],
            mag_bias_rad=float(x[MAG_BIAS]),
        )


if __name__ == "__main__":
    print(ekf_step_source(), end="")
