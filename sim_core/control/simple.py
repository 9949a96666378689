"""PID controllers for the simple operations (thesis §6.5.1, §7.3.1; SPEC §7).

- WOB controller (eq. 6.43–6.47): Ṗ_wob = G·u − K_wc·ROP with G = k_hm·K_wc (N/s per RPM), so
      u = (1/G)·(Kp·P̃ + Ki·∫P̃ − Kd·Ṗ_wob + K_wc·ROP),   P̃ = P_ref − P_wob,
  with ROP feed-forward; Kp = 3, Ki = 1, Kd = 2 gives ζ = 1, ω_n = 0.33 rad/s (eq. 6.48).
  Off bottom the command is limited to the approach speed and the integrator is frozen.
- Orientation controller (eq. 6.37–6.42): φ̇ = 2π/60·u and the thesis's
      u = (60/2π)·(kp·(φ_r − φ) + ki·∫(φ_r − φ) − kd·φ̇)
  solved for u with φ̇ = u (the derivative acts on the rate the command itself sets):
      u = (60/2π)·(kp·e + ki·∫e)/(1 + kd) + feed-forward of the reference rate;
  kp = 10, ki = 5, kd = 4 gives ζ = 1, ω_n = 1 rad/s (eq. 6.42).
"""

from __future__ import annotations

from sim_core.config import GainsPID, Scenario
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.control.pid import PID
from sim_core.model import ModelParams, ParamStore, as_store
from sim_core.plant import Command
from sim_core.supervisor import Mode
from sim_core.units import RAD_S_TO_RPM


class WOBController:
    """Hoisting-motor command (RPM) that holds the WOB at a set point."""

    def __init__(self, gains: GainsPID, params: ParamStore | ModelParams, speed_limit_rpm: float):
        self.store = as_store(params)
        p = self.store.params  # hoist and load cell: a bent-sub change leaves them as they are
        self.g = p.k_hm_m_s_per_rpm * p.k_wc_n_m  # N/s per RPM
        self.pid = PID(gains.kp, gains.ki, 0.0, -speed_limit_rpm * self.g, speed_limit_rpm * self.g)
        self.kd = gains.kd
        self.prev_wob: float | None = None
        self.wob_rate = 0.0

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    def reset(self) -> None:
        self.pid.reset()
        self.prev_wob = None
        self.wob_rate = 0.0

    def step(
        self,
        wob_ref_n: float,
        wob_n: float,
        rop_m_s: float,
        dt: float,
        approach_rpm: float,
        on_bottom: bool,
    ) -> float:
        if self.prev_wob is not None:
            raw = (wob_n - self.prev_wob) / dt
            self.wob_rate += dt / (0.5 + dt) * (raw - self.wob_rate)
        self.prev_wob = wob_n
        err = wob_ref_n - wob_n
        ff = self.store.params.k_wc_n_m * rop_m_s - self.kd * self.wob_rate
        v = self.pid.step(err, dt, rate=0.0, freeze=not on_bottom) + ff
        u = v / self.g
        limit = self.pid.hi / self.g if on_bottom else approach_rpm
        return max(-limit, min(limit, u))


class OrientationController:
    """Top-drive position control of the tool face φ; output TD speed in RPM."""

    def __init__(self, gains: GainsPID, limit_rpm: float):
        self.kp, self.ki, self.kd = gains.kp, gains.ki, gains.kd
        self.limit = limit_rpm
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def step(self, phi_ref: float, phi: float, dt: float, ref_rate_rad_s: float = 0.0) -> float:
        e = phi_ref - phi
        trial = self.integral + e * dt
        u = RAD_S_TO_RPM * ((self.kp * e + self.ki * trial) / (1.0 + self.kd) + ref_rate_rad_s)
        if abs(u) < self.limit:
            self.integral = trial
        return max(-self.limit, min(self.limit, u))


class SimpleOperations:
    """Commands for every mode except directional drilling."""

    def __init__(self, sc: Scenario, params: ParamStore | ModelParams):
        self.sc = sc
        op = sc.operation
        params = as_store(params)
        self.wob = WOBController(sc.controller.wob, params, sc.rig.hm_speed_limit_rpm)
        self.orient = OrientationController(
            sc.controller.orientation, sc.controller.td_slide_limit_rpm
        )
        self.k_hm = params.params.k_hm_m_s_per_rpm
        self.op = op

    def reset(self) -> None:
        self.wob.reset()
        self.orient.reset()

    def hoist(self, ctx: ControlContext, speed_rpm: float) -> float:
        """HM command to reach the hoist target: P control on position, speed-limited."""
        # aim 2 mm past the target so the approach ends instead of creeping up to it
        dz = ctx.hoist_target_m - 0.002 - ctx.meas.hm_pos_m  # negative: go up
        u = 2.0 * dz / self.k_hm
        return max(-speed_rpm, min(speed_rpm, u))

    def hold_wob(self, ctx: ControlContext, wob_ref_n: float) -> float:
        return self.wob.step(
            wob_ref_n,
            ctx.meas.wob_n,
            ctx.est.rop_m_s,
            ctx.dt_s,
            self.op.approach_speed_rpm,
            ctx.est.on_bottom or ctx.meas.wob_n > 1.0,
        )

    def step(self, ctx: ControlContext) -> ControlOutput:
        if ctx.entered:
            self.reset()
        op = self.op
        mode = ctx.mode
        # vertical drilling first: most of the ticks here, and each `Mode.X` looked up costs
        # ~0.2 µs on Python 3.11 (EnumType.__getattr__)
        if mode == Mode.VERTICAL_DRILLING:
            cmd = Command(op.td_vertical_rpm, self.hold_wob(ctx, op.wob_ref_n), True)
        elif mode == Mode.TAG_ROCK:
            cmd = Command(0.0, self.hold_wob(ctx, op.t_tag_n + 5.0), False)
        elif mode == Mode.HOIST_UP or mode == Mode.VERTICAL_TERMINATE:
            cmd = Command(0.0, self.hoist(ctx, op.hoist_speed_rpm), False)
        elif mode == Mode.DIRECTIONAL_TERMINATE:
            cmd = Command(0.0, self.hoist(ctx, op.terminate_speed_rpm), True)
        elif mode == Mode.INITIALIZE:
            if ctx.phase == "vertical":
                cmd = Command(op.td_vertical_rpm, 0.0, True)
            else:
                cmd = Command(self._orient(ctx), 0.0, True)
        elif mode == Mode.ORIENT_BIT:
            cmd = Command(self._orient(ctx), 0.0, False)
        else:  # FINISHED, ABORTED, SURVEY hold still
            cmd = Command(0.0, 0.0, False)
        return ControlOutput(cmd, slide_fraction=0.0, sliding=False)

    def _orient(self, ctx: ControlContext) -> float:
        """TD command (RPM) turning the tool face onto the reference (held where it is
        without one)."""
        phi = float(ctx.est.x[3])  # a float: the element's number, at scalar arithmetic's cost
        ref = phi if ctx.phi_ref is None else ctx.phi_ref
        return self.orient.step(ref, phi, ctx.dt_s)
