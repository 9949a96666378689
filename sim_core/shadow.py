"""Shadow mode: the twin's model predicting alongside the rig, and the residuals it leaves.

From the commands the rig acts on — the set-points a connected rig reports (top-drive speed,
block velocity), the twin's own commands when the rig follows them (simulation, `--control`),
or else the motor speeds the rig measures — a noise-free copy of the simulated rig
(`plant.Plant`, so `model.derivative`, the motors' slew limits, the ROP logic and the load cell,
written once) predicts what the sensors should read. Each tick:

    residual = measured − predicted          (per sample, SI)
    WOB       load cell − the model's P_wob, N
    inc, az   the tool axis's inclination and azimuth from the IMU's (θ, ψ) − the same of the
              reading the model predicts: `sensors.gravity_tilt_angles` of the predicted attitude
              with the EKF's accelerometer-bias estimate (the measurement function written once,
              so a known sensor bias is not a residual), rad; az wrapped to ±π
    depth     hoisting-encoder string position − the model's p_hm, m MD

Re-anchoring (the prediction never drifts without bound): at the first tick and then every
`horizon_s` of the rig's clock the model's state is set from the twin's reading of the rig —
attitude and position from the EKF estimate, string position from the encoder, hole depth from
the estimate's hole MD (so the predicted WOB equals the load cell's on bottom), motor speeds as
measured. A residual therefore measures the model's error over at most one horizon; a fault
that comes on (a drift, a jump) shows within the horizon in which it appears.

Alarm rule: a residual's mean over the last `window_s` past its threshold (WOB N, inclination
°, depth m; for the azimuth its mean × sin(inclination), the sideways part of the tool axis's
direction error in °, and only above `az_min_inc_deg` inclination, where it is defined) for
`persist_s` → that signal in `ShadowRecord.alarms` ("model mismatch or sensor fault"). Thresholds live in the scenario's `shadow` section (`config.ShadowConfig`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from sim_core.config import Scenario
from sim_core.estimation import Estimate
from sim_core.frames import body_axis_i, inclination_azimuth, wrap_to_pi
from sim_core.model import ParamStore
from sim_core.plant import Command, Plant
from sim_core.sensors import Measurement, gravity_tilt_angles
from sim_core.telemetry import SHADOW_SIGNALS, ShadowRecord


def tool_axis_angles(theta: float, psi: float) -> tuple[float, float]:
    """IMU pitch θ and yaw ψ in {Ic} → the tool axis's (inclination, azimuth), rad."""
    return inclination_azimuth(body_axis_i(theta, psi))


class ShadowModel:
    """The model beside the rig (see the module docstring); `step` once per tick."""

    def __init__(self, scenario: Scenario, store: ParamStore):
        self.cfg = cfg = scenario.shadow
        self.dt = scenario.dt_s
        noise = scenario.noise.model_copy(update={"w_omega": 0.0, "w_pos": 0.0})
        quiet = scenario.model_copy(update={"noise": noise})
        # no process noise: the generator is never drawn from
        self.plant = Plant(quiet, np.random.default_rng(scenario.seed), store)
        self.n_window = max(1, round(cfg.window_s / self.dt))
        self.n_persist = max(0, round(cfg.persist_s / self.dt))
        self.thresholds = {
            "wob": cfg.wob_threshold_n,
            "inc": math.radians(cfg.inc_threshold_deg),
            "az": math.radians(cfg.az_threshold_deg),
            "depth": cfg.depth_threshold_m,
        }
        self.az_min_inc = math.radians(cfg.az_min_inc_deg)
        self.reset()

    def reset(self) -> None:
        self.plant.reset()
        self.t_anchor: float | None = None
        self.anchors = 0
        self.window = {k: deque(maxlen=self.n_window) for k in SHADOW_SIGNALS}
        self.over = dict.fromkeys(SHADOW_SIGNALS, 0)

    def _anchor(self, m: Measurement, est: Estimate) -> None:
        x = np.zeros(7)
        x[0:6] = est.x[0:6]
        self.plant.anchor(m.t_s, x, m.hm_pos_m, est.md_m, m.td_rpm, m.hm_rpm)
        self.t_anchor = m.t_s
        self.anchors += 1

    def _predicted_reading(self, est: Estimate) -> tuple[float, float]:
        """The IMU's (inclination, azimuth) the model predicts, with the estimated bias."""
        phi, theta, psi = self.plant.x[3:6].tolist()
        th_m, ps_m = gravity_tilt_angles(phi, theta, psi, est.acc_bias.tolist())
        return tool_axis_angles(th_m, ps_m)

    def _alarms(self, means: dict[str, float], inc_now: float) -> list[str]:
        out = []
        for k in SHADOW_SIGNALS:
            full = len(self.window[k]) == self.n_window
            value = abs(means[k])
            if k == "az":  # the sideways part of the axis's direction error, defined off vertical
                full = full and inc_now >= self.az_min_inc
                value *= math.sin(inc_now)
            past = full and value > self.thresholds[k]
            self.over[k] = self.over[k] + 1 if past else 0
            if past and self.over[k] > self.n_persist:
                out.append(k)
        return out

    def step(self, m: Measurement, est: Estimate, command: Command, inputs: str) -> ShadowRecord:
        """Compare the tick's measurement `m` with the prediction, then drive the model with
        the `command` the rig acts on until the next tick (`inputs` says where it came from)."""
        if self.t_anchor is None or m.t_s - self.t_anchor >= self.cfg.horizon_s - 1e-9:
            self._anchor(m, est)
        p = self.plant
        inc_m, az_m = tool_axis_angles(m.imu_theta, m.imu_psi)
        inc_p, az_p = self._predicted_reading(est)
        wob_p = float(p.x[6])
        res = (m.wob_n - wob_p, inc_m - inc_p, wrap_to_pi(az_m - az_p), m.hm_pos_m - p.p_hm)
        means = {}
        for k, v in zip(SHADOW_SIGNALS, res, strict=True):
            w = self.window[k]
            if math.isfinite(v):
                w.append(v)
            means[k] = sum(w) / len(w) if w else math.nan
        rec = ShadowRecord(
            inputs=inputs,
            td_rpm_in=float(command.td_rpm),
            hm_rpm_in=float(command.hm_rpm),
            since_anchor_s=m.t_s - (self.t_anchor or 0.0),
            pred_wob_n=wob_p,
            pred_inc_rad=inc_p,
            pred_az_rad=az_p,
            pred_depth_m=p.p_hm,
            res_wob_n=res[0],
            res_inc_rad=res[1],
            res_az_rad=res[2],
            res_depth_m=res[3],
            mean_wob_n=means["wob"],
            mean_inc_rad=means["inc"],
            mean_az_rad=means["az"],
            mean_depth_m=means["depth"],
            alarms=self._alarms(means, inc_p),
        )
        p.step(command)
        return rec
