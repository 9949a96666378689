"""The twin loop: source → estimator → supervisor → reference → controller → command, one Frame
per tick (ARCHITECTURE "the one idea"). `step()` advances one tick; `run()` drives a whole
operation and returns the frames' time series and the summary.

The loop reads like the thesis's block diagram (Fig. 7.1):
    m   = source.step(command)          # simulated rig or a connected one
    est = estimator.step(m)             # EKF
    mode = supervisor.step(t, m, est)   # state machine and safety sequences
    ref = tracker.update(bit)           # reference path, lookahead, tool-face reference
    command = controller.step(ctx)      # simple-operation PIDs or the directional controller

Guidance (SPEC §9) is computed every GUIDANCE_EVERY ticks three ways and carried in the Frame:
from the estimate (what the rig knows: the EKF's bit and hole direction), from the truth (in
simulation), and from the surveys (the last station projected to the bit, once there is one).
When surveys are on (`operation.survey_interval_m`) the SURVEY mode's stations are taken here
(`survey_mode.SurveyTaker`) and booked in `self.survey_log`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sim_core.config import Scenario, ScenarioError, drillstring_limits
from sim_core.control import make_directional
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.control.directional_pid import steering_demand
from sim_core.control.simple import SimpleOperations
from sim_core.estimation import EKFEstimator, Estimate
from sim_core.frames import control_to_inertial, inclination_azimuth, unwrap_near
from sim_core.guidance import TargetGuidance, guidance_for_targets
from sim_core.model import ModelParams
from sim_core.planning import PATH_BUILDERS, ReferencePath, ReferenceTracker, bent_angle_for_dls
from sim_core.planning.bending import with_bending_warnings
from sim_core.plant import Command
from sim_core.scoring import horizontal_miss_at_tvd, target_errors
from sim_core.sensors import Measurement
from sim_core.sources import SimulatedRig, Source
from sim_core.supervisor import END_MODES, Mode, Supervisor
from sim_core.survey_mode import SurveyLog, SurveyTaker, sensor_offset_m, survey_command
from sim_core.telemetry import Frame

TANGENT_MEMORY_M = 0.003  # hole direction: exponential memory of the bit's recent motion
GUIDANCE_EVERY = 10  # ticks between guidance updates


class HoleDirection:
    """Hole direction in {I} from the bit's recent motion: an exponential memory of the
    position increments over TANGENT_MEMORY_M of hole (vertical before the bit moves)."""

    def __init__(self) -> None:
        self.v = np.array([0.0, 0.0, 1.0]) * TANGENT_MEMORY_M
        self.last_i = np.zeros(3)

    def update(self, bit_i: np.ndarray) -> np.ndarray:
        """Feed the bit position now; returns the unit hole direction."""
        d = bit_i - self.last_i
        step = math.sqrt(float(d @ d))
        if step > 0.0:
            self.v = self.v * math.exp(-step / TANGENT_MEMORY_M) + d
            self.last_i = bit_i
        return self.unit

    @property
    def unit(self) -> np.ndarray:
        return self.v / math.sqrt(float(self.v @ self.v))


def build_reference(sc: Scenario, params: ModelParams) -> tuple[ReferencePath, ModelParams]:
    """The scenario's reference path from the kick-off; a circle may set the bent angle."""
    method = sc.path.method
    if method not in PATH_BUILDERS:
        raise ScenarioError(
            f"path.method: '{method}' is not available (have: {', '.join(sorted(PATH_BUILDERS))})"
        )
    kickoff = np.array([0.0, 0.0, sc.operation.pilot_depth_m])
    targets = np.asarray(sc.targets, dtype=float)
    kw = {"samples": sc.path.samples}
    if method == "spline":
        kw["vertical_start"] = sc.path.vertical_start
    if method not in ("spline", "circle"):
        kw["scenario"] = sc
        kw["params"] = params
    try:
        path = PATH_BUILDERS[method](kickoff, targets, **kw)
    except ValueError as exc:
        raise ScenarioError(f"path.method {method}: {exc}") from None
    if method == "circle" and sc.path.set_bent_angle_from_circle:
        alpha = bent_angle_for_dls(path.info["dls_rad_m"], sc.bha.l1_m, sc.bha.l2_m, sc.path.k_s)
        params = ModelParams.from_scenario(sc, bent_angle_deg=math.degrees(alpha))
    course = sc.drillstring.curvature_course_m
    path = with_bending_warnings(path, drillstring_limits(sc), params.dls_rad_m, course)
    return path, params


@dataclass
class RunResult:
    summary: dict
    rows: list[dict] = field(repr=False)
    path: ReferencePath = field(repr=False)
    true_path_i: np.ndarray = field(repr=False)
    est_path_i: np.ndarray = field(repr=False)
    survey: SurveyLog | None = field(default=None, repr=False)  # the stations of the run
    scenario: Scenario | None = field(default=None, repr=False)


class Twin:
    """One drilling operation: the simulated rig (or another source) and the twin that runs it."""

    def __init__(self, scenario: Scenario, source: Source | None = None, seed: int | None = None):
        self.sc = scenario
        self.seed = scenario.seed if seed is None else seed
        base = ModelParams.from_scenario(scenario)
        self.path, self.params = build_reference(scenario, base)
        self.targets_i = np.asarray(scenario.targets, dtype=float)
        self.source: Source = source or SimulatedRig(scenario, self.params)
        self.source.set_params(self.params)
        op = scenario.operation
        self.estimator = EKFEstimator(
            scenario.estimator, self.params, scenario.dt_s, op.on_bottom_wob_n
        )
        self.supervisor = Supervisor(
            op,
            final_depth_m=float(self.targets_i[-1, 2]),
            rop_nominal_m_s=scenario.rop.nominal_m_s,
            td_vertical_rpm=op.td_vertical_rpm,
            spinup_s=scenario.rig.downhole_motor_spinup_s,
            survey_offset_m=sensor_offset_m(scenario),
            drillstring=drillstring_limits(scenario),
        )
        self.survey_taker = SurveyTaker(scenario, self.params.alpha_rad)
        self.simple = SimpleOperations(scenario, self.params)
        self.directional = make_directional(scenario, self.params, self.simple)
        self.tracker = ReferenceTracker(self.path, lookahead_m=scenario.controller.lookahead_m)
        self.fired: set[int] = set()
        self.reset(self.seed)

    # ------------------------------------------------------------------ lifecycle
    def reset(self, seed: int | None = None) -> None:
        self.seed = self.seed if seed is None else seed
        self.meas: Measurement = self.source.reset(self.seed)
        self.estimator.reset()
        self.supervisor.reset()
        self.simple.reset()
        self.directional.reset()
        self.tracker.reset()
        self.fired = set()
        self.t = 0.0
        self.tick = 0
        self.hole_dir = HoleDirection()  # from the estimated bit
        self.next_target = 0
        self._steer: tuple | None = None  # (track, aim, dls_required, φ_r), refreshed periodically
        self._steer_due = 0.0
        self.guidance: list = []
        self.guidance_truth: list = []
        self.guidance_survey: list = []
        self.guidance_at_targets: list[dict] = []
        self.truth_hole_dir = HoleDirection()  # from the true bit (simulation only)
        self.survey_log = SurveyLog()
        self.survey_taker.start()
        self.fallbacks = 0
        self.last_frame: Frame | None = None
        self.pending_jam = False

    @property
    def done(self) -> bool:
        return self.supervisor.mode in END_MODES or self.t >= self.sc.max_sim_time_s

    # ------------------------------------------------------------------ rig-floor actions
    def jam(self) -> None:
        """Jam drilling: stall the downhole motor (SPEC §3); the supervisor must notice."""
        self.source.jam()

    def set_bent_angle(self, bent_angle_deg: float) -> None:
        """Fit another bent sub: new model parameters everywhere the model is used."""
        self.params = ModelParams.from_scenario(self.sc, bent_angle_deg=bent_angle_deg)
        self.source.set_params(self.params)
        self.estimator.set_params(self.params)
        self.simple.set_params(self.params)
        self.directional.set_params(self.params)

    # ------------------------------------------------------------------ the tick
    def _survey_guidance(self, est: Estimate, tangent_i: np.ndarray) -> list[TargetGuidance]:
        """Guidance from the last survey station projected to the bit (empty before one)."""
        if not len(self.survey_log):
            return []
        p, st = self.survey_log.projected_to_bit(est.md_m, tangent_i)
        return guidance_for_targets(p, st.tangent_i, self.targets_i, self.params.dls_rad_m)

    def _take_survey(self, est: Estimate, tangent_i: np.ndarray) -> None:
        """The supervisor closed a survey's measuring window: qualify and book the station."""
        sup = self.supervisor
        rec = self.survey_taker.finish(
            self.t, est, retakes=sup.survey_retakes, offset_m=sup.sensor_offset()
        )
        if not rec.qualified and sup.retake_survey(self.t, rec.qc_reason):
            self.survey_taker.start()
            return
        self.survey_log.add(rec)
        if rec.position_i is None:
            return
        rec.guidance = self._survey_guidance(est, tangent_i)
        op = self.sc.operation
        if op.survey_update_estimator:
            p_bit, _ = self.survey_log.projected_to_bit(est.md_m, tangent_i)
            self.estimator.position_update(p_bit, op.survey_position_std_m)

    def _record_target_depth(self, k: int, bit_i, tangent_i, est: Estimate, truth) -> None:
        """Guidance when the (estimated) bit reaches target k's depth, for targets k…n."""
        dls = self.params.dls_rad_m
        entry = {
            "target": k,
            "t_s": self.t,
            "md_m": est.md_m,
            "estimate": [
                g.as_dict() for g in guidance_for_targets(bit_i, tangent_i, self.targets_i, dls)[k:]
            ],
        }
        if truth is not None:
            tb = control_to_inertial(truth.x[0:3])
            gt = guidance_for_targets(tb, self.truth_hole_dir.unit, self.targets_i, dls)
            entry["truth"] = [g.as_dict() for g in gt[k:]]
        if len(self.survey_log):
            entry["survey"] = [g.as_dict() for g in self._survey_guidance(est, tangent_i)[k:]]
        self.guidance_at_targets.append(entry)

    def _events(self, truth_depth: float) -> None:
        for k, ev in enumerate(self.sc.events):
            if k in self.fired:
                continue
            hit = (ev.at_time_s is not None and self.t >= ev.at_time_s) or (
                ev.at_depth_m is not None
                and truth_depth >= ev.at_depth_m
                and self.supervisor.mode in (Mode.VERTICAL_DRILLING, Mode.DIRECTIONAL_DRILLING)
            )
            if hit:
                self.fired.add(k)
                if ev.action == "jam":
                    self.jam()
                elif ev.action == "solver_failure" and hasattr(self.directional, "inject_failure"):
                    self.directional.inject_failure(ev.duration_s or 10.0)

    def step(self) -> Frame:
        """One tick: estimate, supervise, steer, command the source; returns the Frame."""
        sc = self.sc
        m = self.meas
        truth = self.source.truth()
        est: Estimate = self.estimator.step(m)
        bit_i = control_to_inertial(est.x[0:3])
        tangent_i = self.hole_dir.update(bit_i)
        if truth is not None:
            self.truth_hole_dir.update(control_to_inertial(truth.x[0:3]))
        while (
            self.next_target < len(self.targets_i)
            and bit_i[2] > self.targets_i[self.next_target, 2]
        ):
            self._record_target_depth(self.next_target, bit_i, tangent_i, est, truth)
            self.next_target += 1

        sup = self.supervisor
        track = aim = None
        phi_ref = None
        ctx = ControlContext(
            t_s=self.t,
            dt_s=sc.dt_s,
            mode=sup.mode,
            phase=sup.phase,
            entered=False,
            est=est,
            meas=m,
            params=self.params,
            scenario=sc,
            hoist_target_m=sup.hoist_target_m,
            phi_ref=None,
            dls_required_rad_m=0.0,
            track=None,
            bit_i=bit_i,
            tangent_i=tangent_i,
            aim_i=None,
            targets_i=self.targets_i,
            next_target=self.next_target,
            path=self.path,
        )
        if sup.phase == "directional":
            if self._steer is None or self.t >= self._steer_due:
                track = self.tracker.update(bit_i)
                aim = track.ref_i
                if sc.controller.target_aim and self.next_target < len(self.targets_i):
                    tgt = self.targets_i[self.next_target]
                    if float(np.linalg.norm(tgt - bit_i)) < 2.0 * sc.controller.lookahead_m:
                        aim = tgt
                ctx.track, ctx.aim_i = track, aim
                dls_req, phi_ref = steering_demand(ctx)
                self._steer = (track, aim, dls_req, phi_ref)
                self._steer_due = self.t + sc.controller.reference_period_s - 1e-9
            track, aim, dls_req, phi_ref = self._steer
            ctx.track, ctx.aim_i, ctx.dls_required_rad_m = track, aim, dls_req
            if phi_ref is not None:  # the same tool face, on the turn nearest the roll now
                phi_ref = unwrap_near(phi_ref, est.x[3])
        orient_err = 0.0 if phi_ref is None else phi_ref - est.x[3]

        mode = sup.step(self.t, m, est, orient_err)
        ctx.mode, ctx.phase, ctx.entered = mode, sup.phase, sup.entered
        ctx.hoist_target_m, ctx.phi_ref = sup.hoist_target_m, phi_ref
        if mode == Mode.DIRECTIONAL_DRILLING:
            out: ControlOutput = self.directional.step(ctx)
        elif mode == Mode.SURVEY:
            if sup.entered:
                self.survey_taker.start()
            if sup.survey_stage == "measure":
                self.survey_taker.add(m, est)
            elif sup.survey_ready:
                self._take_survey(est, tangent_i)
            out = survey_command(ctx, self.simple, sup.survey_stage)
        else:
            out = self.simple.step(ctx)
        if out.fallback:
            self.fallbacks += 1
        cmd: Command = out.command
        if self.tick % GUIDANCE_EVERY == 0:
            self.guidance = guidance_for_targets(
                bit_i, tangent_i, self.targets_i, self.params.dls_rad_m
            )
            if truth is not None:
                self.guidance_truth = guidance_for_targets(
                    control_to_inertial(truth.x[0:3]),
                    self.truth_hole_dir.unit,
                    self.targets_i,
                    self.params.dls_rad_m,
                )
            self.guidance_survey = self._survey_guidance(est, tangent_i)

        frame = self._frame(m, est, bit_i, mode, out, phi_ref, track, aim, truth)
        if truth is not None:
            self._events(float(truth.x[0]))
        else:
            self._events(float(est.x[0]))
        self.meas = self.source.step(cmd)
        self.t = self.meas.t_s
        self.tick += 1
        self.last_frame = frame
        return frame

    def _frame(self, m, est, bit_i, mode, out, phi_ref, track, aim, truth) -> Frame:
        inc, az = inclination_azimuth(self.hole_dir.v)
        tr = None
        if truth is not None:
            p = control_to_inertial(truth.x[0:3])
            tr = {
                "x_m": p[0],
                "y_m": p[1],
                "z_m": p[2],
                "phi": truth.x[3],
                "theta": truth.x[4],
                "psi": truth.x[5],
                "wob_n": truth.x[6],
                "rop_m_s": truth.rop_m_s,
                "p_hm_m": truth.p_hm_m,
                "l_drilled_m": truth.l_drilled_m,
                "jammed": int(truth.jammed),
            }
        return Frame(
            t_s=m.t_s,
            mode=mode.value,
            phase=self.supervisor.phase,
            reason=self.supervisor.reason,
            hm_pos_m=m.hm_pos_m,
            hm_rpm=m.hm_rpm,
            td_rpm=m.td_rpm,
            td_angle_rad=m.td_angle_rad,
            td_torque_nm=m.td_torque_nm,
            wob_n=m.wob_n,
            imu_phi=m.imu_phi,
            imu_theta=m.imu_theta,
            imu_psi=m.imu_psi,
            est_pos_i=bit_i,
            est_euler=est.x[3:6].copy(),
            est_inc_rad=inc,
            est_az_rad=az,
            est_md_m=est.md_m,
            est_bit_md_m=est.bit_md_m,
            est_rop_m_s=est.rop_m_s,
            est_bias=est.bias,
            est_pos_var_m2=float(est.p_diag[0:3].sum()),
            on_bottom=est.on_bottom,
            cmd_td_rpm=out.command.td_rpm,
            cmd_hm_rpm=out.command.hm_rpm,
            cmd_motor_on=out.command.motor_on,
            slide_fraction=out.slide_fraction,
            sliding=out.sliding,
            dls_required_rad_m=out.dls_required_rad_m,
            solve_time_s=out.solve_time_s,
            ctrl_status=out.status,
            fallback=out.fallback,
            phi_ref=phi_ref,
            ref_pos_i=None if track is None else track.ref_i,
            aim_pos_i=aim,
            cross_track_m=None if track is None else track.cross_track_m,
            next_target=self.next_target,
            guidance=self.guidance,
            truth=tr,
            guidance_truth=self.guidance_truth,
            guidance_survey=self.guidance_survey,
            survey_stage=self.supervisor.survey_stage,
            survey_count=len(self.survey_log),
        )

    # ------------------------------------------------------------------ whole run
    def run(self, progress: Callable[[float, str], None] | None = None) -> RunResult:
        """Drill the whole operation (or until max_sim_time_s); returns series and summary."""
        wall0 = time.perf_counter()
        rows: list[dict] = []
        true_path: list[np.ndarray] = []
        est_path: list[np.ndarray] = []
        last_report = -1e9
        while not self.done:
            f = self.step()
            rows.append(f.row())
            est_path.append(f.est_pos_i)
            if f.truth is not None:
                true_path.append(np.array([f.truth["x_m"], f.truth["y_m"], f.truth["z_m"]]))
            if progress is not None and f.t_s - last_report >= 10.0:
                last_report = f.t_s
                progress(f.t_s, f.mode)
        wall = time.perf_counter() - wall0
        tp = np.array(true_path) if true_path else np.zeros((0, 3))
        ep = np.array(est_path)
        return RunResult(
            self.summary(tp, ep, wall), rows, self.path, tp, ep, self.survey_log, self.sc
        )

    def summary(self, true_path_i: np.ndarray, est_path_i: np.ndarray, wall_s: float) -> dict:
        sup = self.supervisor
        durations: dict[str, float] = {}
        marks = [(0.0, Mode.TAG_ROCK.value)] + [(tr.t_s, tr.to_mode) for tr in sup.transitions]
        for (t0, name), (t1, _) in zip(marks, marks[1:] + [(self.t, "")], strict=True):
            durations[name] = durations.get(name, 0.0) + (t1 - t0)
        err_a = target_errors(true_path_i, self.targets_i) if len(true_path_i) else []
        err_e = target_errors(est_path_i, self.targets_i)
        hmiss = (
            [horizontal_miss_at_tvd(true_path_i, t) for t in self.targets_i]
            if len(true_path_i)
            else []
        )
        return {
            "scenario": self.sc.name,
            "seed": self.seed,
            "controller": self.sc.controller.kind,
            "steering": self.sc.controller.steering,
            "path_method": self.sc.path.method,
            "bent_angle_deg": math.degrees(self.params.alpha_rad),
            "bha_dls_deg_m": math.degrees(self.params.dls_rad_m),
            "targets": self.targets_i.tolist(),
            "finished": sup.mode == Mode.FINISHED,
            "final_mode": sup.mode.value,
            "score_actual": float(sum(err_a)) if err_a else None,
            "score_estimated": float(sum(err_e)),
            "target_errors_actual": err_a,
            "target_errors_estimated": err_e,
            "horizontal_miss_at_tvd_actual": hmiss,
            "sim_time_s": self.t,
            "wall_time_s": wall_s,
            "realtime_factor": self.t / wall_s if wall_s > 0 else None,
            "state_durations": durations,
            "transitions": [tr.as_dict() for tr in sup.transitions],
            "safety_sequences": sup.safety_count,
            "fallbacks": self.fallbacks,
            "path_warnings": list(self.path.warnings),
            "path_length_m": self.path.length_m,
            "guidance_at_targets": self.guidance_at_targets,
            "survey": self._survey_summary(true_path_i),
        }

    def _survey_summary(self, true_path_i: np.ndarray) -> dict:
        """Survey count and quality; in simulation, the survey's bit position against the truth."""
        log = self.survey_log
        recs = log.records
        out = {
            "interval_m": self.sc.operation.survey_interval_m,
            "sensor_offset_m": self.survey_taker.offset,
            "stations": len(log),
            "taken": len(recs),
            "failed_qc": sum(1 for r in recs if not r.qualified),
            "retakes": sum(r.retakes for r in recs),
            "bit_error_actual_m": None,
        }
        if len(log) and len(true_path_i):
            est = self.estimator.estimate()
            p, _ = log.projected_to_bit(est.md_m, self.hole_dir.unit)
            out["bit_projected_i"] = p.tolist()
            out["bit_error_actual_m"] = float(np.linalg.norm(p - true_path_i[-1]))
        return out
