"""The simulated rig's truth: model integration, motors, load cell, ROP logic and jams.

Integration is forward Euler at the scenario's dt (thesis §2.5) of `model.derivative`, with
process noise (thesis §7.4.1, §8.3.2): white noise of power w_ω on the Euler-rate channels and
w_pos on the position-rate channels, i.e. a two-sided spectral density (units²/s). A sample of
variance w/dt added to the rate over a step of dt adds N(0, w·dt) to the state; the noise acts
only while the bit is drilling (ROP > 0), since it stands for the rock's effect on the hole.

The Euler step runs in the kernel `kernels.euler_kernel()` generated from `model.derivative`
(numba-compiled) when numba is available, or through `model.derivative` itself (the pure path);
both give the same numbers (tested per tick), and `Plant.kernel` says which ran.

Beyond the 7 states the plant keeps the hoisting-motor position p_hm and the drilled length
l_drilled (both measured depth, m, positive down, 0 where the bit first tags the rock); the
load cell is the spring P_wob = max(0, K_wc·(p_hm − l_drilled)) (eq. 6.17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.config import Scenario
from sim_core.kernels import euler_kernel, param_vector
from sim_core.model import (
    ModelParams,
    ParamStore,
    as_store,
    derivative,
    hoist_speed_m_s,
    load_cell_wob,
)


@dataclass
class Command:
    """What the twin sends the rig each tick (RPM; the downhole motor on or off)."""

    td_rpm: float = 0.0
    hm_rpm: float = 0.0
    motor_on: bool = False


@dataclass
class PlantState:
    """Truth of the simulated rig (SI; motor speeds in RPM)."""

    t_s: float
    x: np.ndarray  # [x_c, y_c, z_c, φ, θ, ψ, P_wob]
    p_hm_m: float
    l_drilled_m: float
    td_rpm: float
    hm_rpm: float
    td_angle_rad: float
    rop_m_s: float
    torque_nm: float
    jammed: bool
    on_bottom: bool
    motor_ready: bool


def _slew(current: float, target: float, rate: float, dt: float) -> float:
    step = rate * dt
    return current + max(-step, min(step, target - current))


class Plant:
    """Truth integration of the rig for one scenario; `step(command)` advances by dt.

    `fast=False` takes the pure path (`model.derivative`) even when the compiled kernel exists.
    """

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        params: ParamStore | ModelParams,
        fast: bool = True,
    ):
        self.sc = scenario
        self.store = as_store(params)
        self.rng = rng
        self.dt = scenario.dt_s
        self._euler = euler_kernel() if fast else None
        self.kernel = "python" if self._euler is None else "numba"
        self._theta_for: ModelParams | None = None
        self._theta = np.zeros(0)
        self._u = np.zeros(2)
        self._rop_dt = np.array([0.0, self.dt])
        # per-run constants of the tick: the rig's limits and the process noise's σ per step
        # (one draw of 6 normals: the Euler-rate channels' 3, then the position channels' 3)
        rig, nz = scenario.rig, scenario.noise
        self._td_limit, self._hm_limit = rig.td_speed_limit_rpm, rig.hm_speed_limit_rpm
        self._td_accel, self._hm_accel = rig.td_accel_limit_rpm_s, rig.hm_accel_limit_rpm_s
        self._spinup_s = rig.downhole_motor_spinup_s
        self._noisy = nz.w_omega > 0.0 or nz.w_pos > 0.0
        sd_omega, sd_pos = math.sqrt(nz.w_omega * self.dt), math.sqrt(nz.w_pos * self.dt)
        self._noise_sd = np.array([sd_omega] * 3 + [sd_pos] * 3)
        self.reset()

    def reset(self) -> None:
        self.t = 0.0
        self.x = np.zeros(7)
        self.p_hm = -self.sc.rig.start_height_m
        self.l_drilled = 0.0
        self.td_rpm = 0.0
        self.hm_rpm = 0.0
        self.td_angle = 0.0
        self.rop = 0.0
        self.torque = 0.0
        self.jammed = False
        self.motor_on_time = 0.0
        self.on_bottom = False

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    def anchor(
        self,
        t_s: float,
        x: np.ndarray,
        p_hm_m: float,
        l_drilled_m: float,
        td_rpm: float,
        hm_rpm: float,
    ) -> None:
        """Put the plant in a given state (a shadow model re-anchored to a rig's measurements):
        time s, state x (the load cell's P_wob is set from p_hm and l_drilled), motor speeds RPM.
        The downhole motor's spin-up and a jam are left as they are."""
        self.t = t_s
        self.x = np.array(x, dtype=float)
        self.p_hm, self.l_drilled = p_hm_m, l_drilled_m
        self.x[6] = load_cell_wob(p_hm_m, l_drilled_m, self.params)
        self.td_rpm, self.hm_rpm = td_rpm, hm_rpm
        self.on_bottom = p_hm_m > l_drilled_m

    def jam(self) -> None:
        """Stall the downhole motor: ROP is 0 until the bit is picked up off bottom."""
        self.jammed = True

    # --------------------------------------------------------------- ROP and torque (SPEC §3)
    def _rop_and_torque(self, motor_ready: bool) -> tuple[float, float]:
        if not (motor_ready and self.on_bottom):
            return 0.0, 0.0
        r = self.sc.rop
        wob = self.x[6]
        if self.jammed:
            return 0.0, 3.0 * r.torque_nm_at_nominal
        if r.model == "thesis":
            rop = r.nominal_m_s
        else:
            rop = min(3.0 * r.nominal_m_s, r.nominal_m_s * (wob / r.wob_ref_n) ** r.wob_exponent)
        return rop, r.torque_nm_at_nominal * wob / r.wob_ref_n

    def step(self, cmd: Command) -> None:
        dt = self.dt
        td_cmd = max(-self._td_limit, min(self._td_limit, cmd.td_rpm))
        hm_cmd = max(-self._hm_limit, min(self._hm_limit, cmd.hm_rpm))
        self.td_rpm = _slew(self.td_rpm, td_cmd, self._td_accel, dt)
        self.hm_rpm = _slew(self.hm_rpm, hm_cmd, self._hm_accel, dt)
        self.motor_on_time = self.motor_on_time + dt if cmd.motor_on else 0.0
        motor_ready = cmd.motor_on and self.motor_on_time >= self._spinup_s

        self.on_bottom = self.p_hm > self.l_drilled
        if self.jammed and not self.on_bottom:
            self.jammed = False
        rop, self.torque = self._rop_and_torque(motor_ready)
        params = self.store.params
        p_hm_next = self.p_hm + dt * hoist_speed_m_s(self.hm_rpm, params)
        # the bit cannot drill past where the string holds it
        self.rop = max(0.0, min(rop, (p_hm_next - self.l_drilled) / dt))

        x = self._euler_step()
        if self.rop > 0.0 and self._noisy:
            w = self._noise_sd * self.rng.standard_normal(6)  # = normal(0, σ) draw by draw
            x[3:6] += w[0:3]
            x[0:3] += w[3:6]
        self.p_hm = p_hm_next
        self.l_drilled += dt * self.rop
        x[6] = load_cell_wob(self.p_hm, self.l_drilled, params)
        self.x = x
        self.td_angle += dt * self.td_rpm * 2.0 * math.pi / 60.0
        self.t += dt

    def _euler_step(self) -> np.ndarray:
        """x + dt·f(x, u, ROP): the compiled kernel, or the model itself (pure path)."""
        if self._euler is None:
            xdot = derivative(self.x, (self.td_rpm, self.hm_rpm), self.params, self.rop)
            return self.x + self.dt * xdot
        params = self.store.params
        if self._theta_for is not params:
            self._theta = param_vector(params)
            self._theta_for = params
        u, rd = self._u, self._rop_dt
        u[0] = self.td_rpm
        u[1] = self.hm_rpm
        rd[0] = self.rop
        x = np.empty(7)
        self._euler(self.x, u, rd, self._theta, x)
        return x

    def snapshot(self) -> PlantState:
        return PlantState(
            t_s=self.t,
            x=self.x.copy(),
            p_hm_m=self.p_hm,
            l_drilled_m=self.l_drilled,
            td_rpm=self.td_rpm,
            hm_rpm=self.hm_rpm,
            td_angle_rad=self.td_angle,
            rop_m_s=self.rop,
            torque_nm=self.torque,
            jammed=self.jammed,
            on_bottom=self.on_bottom,
            motor_ready=self.motor_on_time >= self._spinup_s,
        )
