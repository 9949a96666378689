"""State estimation: the thesis EKF, optionally with accelerometer-bias states (SPEC §8).

EKF (thesis §6.6, eq. 6.49; filterpy's ExtendedKalmanFilter):
  states   [x_c, y_c, z_c, φ, θ, ψ] (+ [b_y, b_z], body-frame accelerometer bias, g units)
  inputs   ω_td (measured TD speed, RPM), ROP (from the hoisting encoder and the load cell),
           DLS (from the BHA), WOB (for the extra build)
  predict  x̄ = x̂ + h·f(x̂, u)             forward Euler of `model.derivative`
           P̄ = F·P·Fᵀ + Q,  F = I + h·∂f/∂x   (Jacobian by CasADi from the same model)
  measure  z = [φ, θ, ψ] from the IMU; with bias states the measurement function is the IMU's own
           `sensors.gravity_tilt_angles`, so a bias that stays fixed in the body while the BHA
           rolls (rotary drilling) becomes observable.
Position is not observable from orientation alone; its covariance grows (thesis §8.5.1).

Depth and ROP (SPEC §8 "beyond"): on bottom, the bit's measured depth is the hoisting-motor
position less the spring compression, md = p_hm − P_wob/K_wc; the hole depth is the running
maximum of that, and ROP its rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from sim_core.backend import CASADI, BufferedFunction
from sim_core.config import EstimatorConfig
from sim_core.frames import inertial_to_control, wrap_to_pi
from sim_core.model import ModelParams, ParamStore, as_store, derivative
from sim_core.sensors import Measurement, gravity_tilt_angles


@dataclass
class Estimate:
    """What the rig knows: position/orientation in {Ic}, bias, depth and ROP, covariance."""

    x: np.ndarray  # [x_c, y_c, z_c, φ, θ, ψ]
    wob_n: float
    bias: np.ndarray  # [b_y, b_z] (zeros without bias states)
    p_diag: np.ndarray
    md_m: float  # hole depth (measured depth) from the encoder and load cell
    bit_md_m: float  # where the bit is now (off bottom: above the hole bottom)
    rop_m_s: float  # filtered ROP for the supervisor
    on_bottom: bool


class DepthTracker:
    """Hole depth and ROP from the hoisting encoder and the load cell (SPEC §8)."""

    def __init__(self, k_wc_n_m: float, on_bottom_wob_n: float, tau_s: float = 1.0):
        self.k = k_wc_n_m
        self.on_bottom_wob = on_bottom_wob_n
        self.tau = tau_s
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
        if on_bottom:
            if not self.started:
                self.started = True
                self.md = max(self.md, bit_md)
            elif bit_md > self.md:
                inc = bit_md - self.md
                self.md = bit_md
        a = dt / (self.tau + dt)
        self.rop_filtered += a * (inc / dt - self.rop_filtered)
        return inc, self.rop_filtered, bit_md, on_bottom


def _ekf_symbols(params: ModelParams, dt: float, with_bias: bool):
    """Symbols of one EKF step built from the model: inputs and (x̄, F, h(x̄), H(x̄))."""
    nx = 8 if with_bias else 6
    xs = ca.SX.sym("x", nx)
    td = ca.SX.sym("td_rpm")
    rop = ca.SX.sym("rop")
    wob = ca.SX.sym("wob")
    x7 = ca.vertcat(xs[0:6], wob)
    f6 = derivative(x7, [td, 0.0], params, rop)[0:6]
    f = ca.vertcat(f6, ca.SX.zeros(nx - 6)) if with_bias else f6
    x_next = xs + dt * f
    fx = ca.jacobian(x_next, xs)
    xp = ca.SX.sym("xp", nx)
    bias = [0.0, xp[6], xp[7]] if with_bias else [0.0, 0.0, 0.0]
    th_m, ps_m = gravity_tilt_angles(xp[3], xp[4], xp[5], bias, CASADI)
    h = ca.vertcat(xp[3], th_m, ps_m)
    hx = ca.jacobian(h, xp)
    h_next = ca.substitute(h, xp, x_next)
    hx_next = ca.substitute(hx, xp, x_next)
    return [xs, td, rop, wob], [x_next, fx, h_next, hx_next]


def _build_functions(params: ModelParams, dt: float, with_bias: bool) -> BufferedFunction:
    """One CasADi function: (x̂, ω_td, ROP, WOB) → (x̄, F, h(x̄), H(x̄)), for filterpy."""
    ins, outs = _ekf_symbols(params, dt, with_bias)
    return BufferedFunction(ca.Function("ekf_model", ins, outs))


def _build_full_step(params: ModelParams, dt: float, with_bias: bool) -> BufferedFunction:
    """The whole EKF step as one CasADi function (the "casadi" back end):

    P̄ = F·P·Fᵀ + Q,   S = H·P̄·Hᵀ + R,   K = P̄·Hᵀ·S⁻¹,   y = wrap(z − h(x̄))
    x̂ = x̄ + K·y,      P̂ = (I − K·H)·P̄·(I − K·H)ᵀ + K·R·Kᵀ   (Joseph form, as filterpy)
    """
    ins, (x_next, fx, h, hx) = _ekf_symbols(params, dt, with_bias)
    nx = x_next.shape[0]
    p = ca.SX.sym("P", nx, nx)
    q = ca.SX.sym("Q", nx, nx)
    r = ca.SX.sym("R", 3, 3)
    z = ca.SX.sym("z", 3)
    p_bar = fx @ p @ fx.T + q
    s = hx @ p_bar @ hx.T + r
    k = ca.solve(s.T, (p_bar @ hx.T).T).T
    e = z - h
    y = ca.atan2(ca.sin(e), ca.cos(e))
    ikh = ca.SX.eye(nx) - k @ hx
    x_post = x_next + k @ y
    p_post = ikh @ p_bar @ ikh.T + k @ r @ k.T
    fn = ca.Function("ekf_step", [*ins, p, q, r, z], [x_post, p_post])
    return BufferedFunction(fn)


def _angle_residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    r = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return wrap_to_pi(r)


class EKFEstimator:
    """The twin's estimator; `step(measurement, td_rpm)` once per tick."""

    def __init__(
        self,
        cfg: EstimatorConfig,
        params: ParamStore | ModelParams,
        dt: float,
        on_bottom_wob_n: float,
    ):
        self.cfg = cfg
        self.store = as_store(params)
        self._version = self.store.version
        self.dt = dt
        self.with_bias = cfg.estimate_bias
        self.nx = 8 if self.with_bias else 6
        self._build()
        self.depth = DepthTracker(self.params.k_wc_n_m, on_bottom_wob_n)
        self.reset()

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    def _follow_store(self) -> None:
        """Another BHA in the store: rebuild the model functions, keep the estimate."""
        if self._version != self.store.version:
            self._version = self.store.version
            self._build()

    def _build(self) -> None:
        if self.cfg.backend == "filterpy":
            self._model = _build_functions(self.params, self.dt, self.with_bias)
        else:
            self._full = _build_full_step(self.params, self.dt, self.with_bias)

    def reset(self) -> None:
        c = self.cfg
        ekf = ExtendedKalmanFilter(dim_x=self.nx, dim_z=3)
        ekf.x = np.zeros(self.nx)
        p0 = np.full(self.nx, c.p0)
        q = np.array([c.q_pos] * 3 + [c.q_angle] * 3 + [c.q_bias] * (self.nx - 6))
        if self.with_bias:
            p0[6:] = c.p0_bias
        ekf.P = np.diag(p0)
        ekf.Q = np.diag(q)
        ekf.R = np.eye(3) * c.r_angle
        self.ekf = ekf
        self.depth.reset()
        self.rop = 0.0
        self.bit_md = 0.0
        self.on_bottom = False
        self.wob = 0.0

    def step(self, m: Measurement) -> Estimate:
        self._follow_store()
        dt = self.dt
        inc, rop_f, self.bit_md, self.on_bottom = self.depth.update(m, dt)
        self.rop = rop_f
        ekf = self.ekf
        z = np.array([m.imu_phi, m.imu_theta, m.imu_psi])
        if self.cfg.backend == "casadi":
            x_post, p_post = self._full(
                ekf.x, m.td_rpm, inc / dt, max(m.wob_n, 0.0), ekf.P, ekf.Q, ekf.R, z
            )
            ekf.x = x_post.copy()
            ekf.P = p_post.copy()
            self.wob = m.wob_n
            return self.estimate()
        # P̄ = F P Fᵀ + Q, x̄ = x̂ + h f(x̂, u)
        x_next, fx, h, hx = self._model(ekf.x, m.td_rpm, inc / dt, max(m.wob_n, 0.0))
        ekf.x = x_next.copy()
        ekf.P = fx @ ekf.P @ fx.T + ekf.Q
        h = h.copy()
        hx = hx.copy()
        # keep the roll state next to the measured roll (the rig's roll is unwrapped)
        ekf.update(z, HJacobian=lambda _x: hx, Hx=lambda _x: h, residual=_angle_residual)
        self.wob = m.wob_n
        return self.estimate()

    def position_update(self, p_i: np.ndarray, std_m: float) -> Estimate:
        """Kalman update with a measured bit position `p_i` in {I} (e.g. a survey station
        projected to the bit, SPEC §8 "survey stations as updates"), std `std_m` per axis.

        z = H·x + v with H = [I₃ 0], R = std²·I:  K = P·Hᵀ·(H·P·Hᵀ + R)⁻¹,
        x̂ = x̄ + K·(z − H·x̄),  P = (I − K·H)·P·(I − K·H)ᵀ + K·R·Kᵀ  (Joseph form).
        """
        ekf = self.ekf
        z = inertial_to_control(np.asarray(p_i, dtype=float))
        hm = np.zeros((3, self.nx))
        hm[:, 0:3] = np.eye(3)
        r = np.eye(3) * std_m**2
        s_mat = hm @ ekf.P @ hm.T + r
        k = ekf.P @ hm.T @ np.linalg.inv(s_mat)
        ekf.x = ekf.x + k @ (z - ekf.x[0:3])
        ikh = np.eye(self.nx) - k @ hm
        ekf.P = ikh @ ekf.P @ ikh.T + k @ r @ k.T
        return self.estimate()

    def estimate(self) -> Estimate:
        x = self.ekf.x
        return Estimate(
            x=x[0:6].copy(),
            wob_n=self.wob,
            bias=x[6:8].copy() if self.with_bias else np.zeros(2),
            p_diag=np.diag(self.ekf.P).copy(),
            md_m=self.depth.md,
            bit_md_m=self.bit_md,
            rop_m_s=self.rop,
            on_bottom=self.on_bottom,
        )
