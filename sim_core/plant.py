"""The simulated rig's truth: model integration, motors, load cell, ROP logic and jams.

Integration is forward Euler at the scenario's dt (thesis §2.5) of `model.derivative`, with
process noise (thesis §7.4.1, §8.3.2): white noise of power w_ω on the Euler-rate channels and
w_pos on the position-rate channels, i.e. a two-sided spectral density (units²/s). A sample of
variance w/dt added to the rate over a step of dt adds N(0, w·dt) to the state; the noise acts
only while the bit is drilling (ROP > 0), since it stands for the rock's effect on the hole.

The tick (motors, ROP, jams, the Euler step, the noise, the load cell) is one function over
numbers, `plant_step.plant_step`, compiled by numba when it is available (`kernels.plant_kernel()`)
or run as plain Python (the pure path); its Euler step is the kernel generated from
`model.derivative`. Both give the same numbers (tested per tick), and `Plant.kernel` says which
ran.

Beyond the 7 states the plant keeps the hoisting-motor position p_hm and the drilled length
l_drilled (both measured depth, m, positive down, 0 where the bit first tags the rock); the
load cell is the spring P_wob = max(0, K_wc·(p_hm − l_drilled)) (eq. 6.17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.config import Scenario
from sim_core.kernels import param_record, param_vector, plant_kernel
from sim_core.model import ModelParams, ParamStore, as_store, load_cell_wob
from sim_core.normal_draws import NormalDraws
from sim_core.plant_step import (
    DT,
    HM_ACCEL,
    HM_LIMIT,
    JAMMED,
    N_CONST,
    N_STATE,
    NOISY,
    P_HM,
    ROP_NOMINAL,
    ROP_THESIS,
    SD_OMEGA,
    SD_POS,
    SPINUP,
    STATE_FIELDS,
    TD_ACCEL,
    TD_LIMIT,
    TORQUE_NOMINAL,
    WOB_EXPONENT,
    WOB_REF,
    plant_step,
)


@dataclass(slots=True)  # one a tick: slots make it cheaper to build
class Command:
    """What the twin sends the rig each tick (RPM; the downhole motor on or off)."""

    td_rpm: float = 0.0
    hm_rpm: float = 0.0
    motor_on: bool = False


@dataclass(slots=True)  # one a tick (`Plant.snapshot`)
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


class Plant:
    """Truth integration of the rig for one scenario; `step(command)` advances by dt.

    The tick is `plant_step.plant_step`, compiled by numba (`kernel` "numba") or run as plain
    Python (`fast=False`, or no numba: `kernel` "python"); the same numbers either way. The
    process noise's normals are drawn from `rng` in blocks and taken in order: the same
    sequence as one draw of 6 a drilling tick. The scalars (`t`, `p_hm`, `jammed`, …) are read
    from the tick's state after each step: set them only through `reset`, `anchor` and `jam`.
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
        kern = plant_kernel() if fast else None
        self._step = plant_step if kern is None else kern
        self.kernel = "python" if kern is None else "numba"
        self._params_for: ModelParams | None = None
        self._u = np.zeros(2)
        self._rop_dt = np.zeros(2)
        self._cmd = np.zeros(3)
        self._no_normals = np.zeros(0)
        rig, nz, r = scenario.rig, scenario.noise, scenario.rop
        c = np.zeros(N_CONST)
        c[DT] = self.dt
        c[TD_LIMIT], c[HM_LIMIT] = rig.td_speed_limit_rpm, rig.hm_speed_limit_rpm
        c[TD_ACCEL], c[HM_ACCEL] = rig.td_accel_limit_rpm_s, rig.hm_accel_limit_rpm_s
        c[SPINUP] = rig.downhole_motor_spinup_s
        self._spinup_s = rig.downhole_motor_spinup_s  # as a float, for `snapshot` every tick
        self._noisy = nz.w_omega > 0.0 or nz.w_pos > 0.0
        c[NOISY] = 1.0 if self._noisy else 0.0
        c[SD_OMEGA], c[SD_POS] = math.sqrt(nz.w_omega * self.dt), math.sqrt(nz.w_pos * self.dt)
        c[ROP_THESIS] = 1.0 if r.model == "thesis" else 0.0
        c[ROP_NOMINAL], c[WOB_REF], c[WOB_EXPONENT] = r.nominal_m_s, r.wob_ref_n, r.wob_exponent
        c[TORQUE_NOMINAL] = r.torque_nm_at_nominal
        self._c = c
        self.reset()

    def reset(self) -> None:
        self._s = np.zeros(N_STATE)
        self._s[P_HM] = -self.sc.rig.start_height_m
        self.x = np.zeros(7)
        self._normals = NormalDraws(self.rng)
        self._read_state()

    def _read_state(self) -> None:
        """The plant's scalars as attributes (floats, and bools for the flags) from `_s`."""
        # one unpacking in STATE_FIELDS' order (tested): a loop of setattr costs ~1.5× as much
        (
            self.t,
            self.td_rpm,
            self.hm_rpm,
            self.motor_on_time,
            self.p_hm,
            self.l_drilled,
            self.rop,
            self.torque,
            self.td_angle,
            jammed,
            on_bottom,
        ) = self._s.tolist()
        self.jammed, self.on_bottom = jammed != 0.0, on_bottom != 0.0

    def _write_state(self) -> None:
        """`_s` from the attributes (after they were set from outside the tick)."""
        self._s[:] = [float(getattr(self, k)) for k in STATE_FIELDS]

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
        self._write_state()

    def jam(self) -> None:
        """Stall the downhole motor: ROP is 0 until the bit is picked up off bottom."""
        self.jammed = True
        self._s[JAMMED] = 1.0

    def step(self, cmd: Command) -> None:
        params = self.store.params
        if self._params_for is not params:
            self._theta = param_vector(params)
            rec = param_record(params)
            self._params = rec.view(np.recarray) if self.kernel == "python" else rec
            self._params_for = params
        normals, k = self._normals.ahead(6) if self._noisy else (self._no_normals, 0)
        c = self._cmd
        c[0], c[1], c[2] = cmd.td_rpm, cmd.hm_rpm, 1.0 if cmd.motor_on else 0.0
        x = np.empty(7)
        k = self._step(
            self._s,
            self.x,
            c,
            self._c,
            self._theta,
            self._params,
            normals,
            k,
            self._u,
            self._rop_dt,
            x,
        )
        if self._noisy:
            self._normals.advance(k)
        self.x = x
        self._read_state()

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
