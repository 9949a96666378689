"""The twin loop: one Frame per tick, read by everything around it (ARCHITECTURE "the one idea").

    m     = source.step(command)                 # the simulated rig, or a connected one
    est   = estimator.step(m)                    # EKF
    fix   = navigation.update(est, truth)        # bit and hole direction in {I}
    want  = steering.demand(...)                 # reference on the path, tool face, build
    mode  = supervisor.step(t, m, est, …)        # drilling state machine, safety sequences
    out   = controller(mode).step(ctx)           # simple-operation PIDs, directional, survey
    frame = Frame(...)                           # measurements, estimate, mode, command, events

`Twin.step()` advances one tick and returns its Frame; `Twin.run()` drives the operation to its
end (or the time limit) and returns a `RunResult` built by the recorder from the Frames alone.
The model parameters are held once (`ParamStore`): every part reads them, so fitting another
bent sub (`set_bent_angle`) reaches the plant, the EKF, the controllers, the survey taker and
the guidance at once.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from sim_core.config import Scenario, drillstring_limits
from sim_core.control import make_directional
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.control.simple import SimpleOperations
from sim_core.control.steering import Demand, Steering
from sim_core.estimation import EKFEstimator, Estimate
from sim_core.frames import inclination_azimuth
from sim_core.model import ModelParams, ParamStore
from sim_core.navigation import Fix, Navigation
from sim_core.planning.reference import build_reference
from sim_core.plant import Command, PlantState
from sim_core.record import RunInfo, RunRecorder, RunResult
from sim_core.rig_floor import RigFloorGuidance
from sim_core.scenario_events import ScenarioEvents
from sim_core.sensors import Measurement
from sim_core.shadow import ShadowModel
from sim_core.sources import SimulatedRig, Source
from sim_core.supervisor import END_MODES, Mode, Supervisor
from sim_core.survey_mode import SurveyRecord, SurveyStage, sensor_offset_m
from sim_core.telemetry import Frame, ShadowRecord, TargetPassed, TruthRecord


class Twin:
    """One drilling operation: the simulated rig (or another source) and the twin that runs it."""

    def __init__(
        self,
        scenario: Scenario,
        source: Source | None = None,
        seed: int | None = None,
        *,
        checkpoint: Callable[[], None] | None = None,
    ):
        """`checkpoint()` is called between the build's slow stages (the reference path, the
        simulated rig, the controllers): a caller that no longer wants this twin raises from it
        to abandon the build there."""
        check = checkpoint or (lambda: None)
        self.sc = scenario
        self.seed = scenario.seed if seed is None else seed
        path, params = build_reference(scenario, ModelParams.from_scenario(scenario))
        check()
        self.store = ParamStore(params)
        self.targets_i = np.asarray(scenario.targets, dtype=float)
        self.source: Source = source or SimulatedRig(scenario, self.store)
        check()
        plant = getattr(self.source, "plant", None)
        self.info = RunInfo(
            scenario=scenario,
            seed=self.seed,
            targets_i=self.targets_i,
            path=path,
            bent_angle_rad=params.alpha_rad,
            bha_dls_rad_m=params.dls_rad_m,
            sensor_offset_m=sensor_offset_m(scenario),
            source="simulation" if source is None else getattr(source, "name", "connected rig"),
            plant_kernel=getattr(plant, "kernel", None),
            imu_kernel=_imu_kernel(self.source),
        )
        op = scenario.operation
        self.estimator = EKFEstimator(
            scenario.estimator, self.store, scenario.dt_s, op.on_bottom_wob_n, scenario.noise
        )
        self.info = dataclasses.replace(self.info, estimator_kernel=self.estimator.kernel)
        self.supervisor = Supervisor(
            op,
            final_depth_m=float(self.targets_i[-1, 2]),
            rop_nominal_m_s=scenario.rop.nominal_m_s,
            td_vertical_rpm=op.td_vertical_rpm,
            spinup_s=scenario.rig.downhole_motor_spinup_s,
            survey_offset_m=self.info.sensor_offset_m,
            drillstring=drillstring_limits(scenario),
        )
        self.navigation = Navigation(self.store, scenario.estimator.hole_direction)
        self.steering = Steering(scenario, path, self.targets_i)
        self.simple = SimpleOperations(scenario, self.store)
        check()
        self.directional = make_directional(scenario, self.store, self.simple)
        check()
        self.info = dataclasses.replace(
            self.info, controller_kernel=getattr(self.directional, "kernel", None)
        )
        self.surveys = SurveyStage(scenario, self.store, self.estimator, self.targets_i)
        self.rig_floor = RigFloorGuidance(self.targets_i, self.store, scenario)
        self.events = ScenarioEvents(scenario.events)
        self.shadow = ShadowModel(scenario, self.store) if scenario.shadow.enabled else None
        # does the rig act on the twin's commands (the simulated rig; a link with control)?
        self.follows_commands = source is None or bool(getattr(source, "follows_commands", False))
        self.reset(self.seed)

    @property
    def params(self) -> ModelParams:
        """The model parameters now."""
        return self.store.params

    @property
    def path(self):
        """The reference path (`info.path`)."""
        return self.info.path

    # ------------------------------------------------------------------ lifecycle
    def reset(self, seed: int | None = None) -> None:
        """Start the operation again (with another noise seed if given)."""
        self.seed = self.seed if seed is None else seed
        self.info = dataclasses.replace(self.info, seed=self.seed)
        self.meas: Measurement = self.source.reset(self.seed)
        for part in (self.estimator, self.supervisor, self.navigation, self.steering):
            part.reset()
        for part in (self.simple, self.directional, self.surveys, self.rig_floor, self.events):
            part.reset()
        if self.shadow is not None:
            self.shadow.reset()
        self.t = 0.0
        self.tick = 0
        self._n_transitions = 0
        self.last_frame: Frame | None = None

    @property
    def terminated(self) -> bool:
        """The operation ended (FINISHED or ABORTED)."""
        return self._ends()[0]

    @property
    def truncated(self) -> bool:
        """The scenario's time limit came before the end."""
        return self._ends()[1]

    @property
    def done(self) -> bool:
        """Terminated or truncated."""
        terminated, truncated = self._ends()
        return terminated or truncated

    def _ends(self) -> tuple[bool, bool]:
        """(terminated, truncated) now: the one test behind the properties (the tick asks it
        once)."""
        terminated = self.supervisor.mode in END_MODES
        return terminated, not terminated and self.t >= self.sc.max_sim_time_s

    # ------------------------------------------------------------------ rig-floor actions
    def jam(self) -> None:
        """Jam drilling: stall the downhole motor (SPEC §3); the supervisor must notice."""
        self.source.jam()

    def set_bent_angle(self, bent_angle_deg: float) -> None:
        """Fit another bent sub: every part reads the new parameters from the one store."""
        self.store.set(ModelParams.from_scenario(self.sc, bent_angle_deg=bent_angle_deg))

    # ------------------------------------------------------------------ the tick
    def step(self) -> Frame:
        """One tick: estimate, supervise, reference, control, command; returns the Frame."""
        frame, _ = self._tick(headless=False)
        assert frame is not None
        return frame

    def _tick(self, headless: bool) -> tuple[Frame | None, Fix]:
        """One tick; (its Frame, the bit's fix). Headless (nobody reads the ticks between
        events): no rig-floor guidance refresh, and a Frame only for a tick with events
        (transitions, a survey booked, targets passed, a fallback) or the last one — None
        otherwise (the run's scores need only the bit positions of the fix,
        `RunRecorder.add_positions`)."""
        m, sup = self.meas, self.supervisor
        truth = self.source.truth()
        est = self.estimator.step(m, update=not self.surveys.holds_imu)
        fix = self.navigation.update(est, truth)
        passed = self.rig_floor.passed(self.t, est, fix, self.surveys.log)
        want = self.steering.demand(self.t, sup.phase, fix, est, self.rig_floor.next_target)
        mode = sup.step(self.t, m, est, want.orient_error(est))
        out, booked = self._control(mode, m, est, fix, want)
        shadow = None
        if not headless:
            self.rig_floor.update(self.tick, est, fix, self.surveys.log)
            shadow = self._shadow(m, est, out.command)
        if self.events.pending:  # most runs have none (or none left)
            self._fire_events(float((est if truth is None else truth).x[0]))
        self.meas = self.source.step(out.command)
        self.t = self.meas.t_s
        self.tick += 1
        news = len(sup.transitions) != self._n_transitions  # since the last Frame
        events = booked is not None or passed or out.fallback or news
        terminated, truncated = self._ends()
        if headless and not (events or terminated or truncated):
            return None, fix
        # what the Frame reads is as it was before the source stepped (stepping the source
        # and the scenario's events change none of it); it tells how the run stands after
        frame = self._frame(m, est, fix, mode, out, want, truth, booked, passed, shadow)
        frame.terminated, frame.truncated = terminated, truncated
        self.last_frame = frame
        return frame, fix

    def _shadow(self, m: Measurement, est: Estimate, command: Command) -> ShadowRecord | None:
        """Shadow mode: the model's prediction from what the rig acts on — the set-points it
        reports, else the twin's command if the rig follows it, else its measured speeds."""
        if self.shadow is None:
            return None
        if m.sp_td_rpm is not None and m.sp_hm_rpm is not None:
            return self.shadow.step(m, est, Command(m.sp_td_rpm, m.sp_hm_rpm, True), "setpoints")
        if self.follows_commands:
            return self.shadow.step(m, est, command, "commands")
        return self.shadow.step(m, est, Command(m.td_rpm, m.hm_rpm, True), "measured")

    def _control(
        self, mode: Mode, m: Measurement, est: Estimate, fix: Fix, want: Demand
    ) -> tuple[ControlOutput, SurveyRecord | None]:
        sup = self.supervisor
        ctx = ControlContext(
            t_s=self.t,
            dt_s=self.sc.dt_s,
            mode=mode,
            phase=sup.phase,
            entered=sup.entered,
            est=est,
            meas=m,
            scenario=self.sc,
            hoist_target_m=sup.hoist_target_m,
            phi_ref=want.phi_ref,
            dls_required_rad_m=want.dls_required_rad_m,
            track=want.track,
            fix=fix,
            aim_i=want.aim_i,
            targets_i=self.targets_i,
            next_target=self.rig_floor.next_target,
            path=self.info.path,
        )
        if mode == Mode.DIRECTIONAL_DRILLING:
            return self.directional.step(ctx), None
        if mode == Mode.SURVEY:
            return self.surveys.step(ctx, self.simple, sup)
        return self.simple.step(ctx), None

    def _frame(
        self,
        m: Measurement,
        est: Estimate,
        fix: Fix,
        mode: Mode,
        out: ControlOutput,
        want: Demand,
        truth: PlantState | None,
        booked: SurveyRecord | None,
        passed: list[TargetPassed],
        shadow: ShadowRecord | None = None,
    ) -> Frame:
        sup, params, floor = self.supervisor, self.store.params, self.rig_floor
        inc, az = inclination_azimuth(self.navigation.hole.v)
        transitions = sup.transitions[self._n_transitions :]
        self._n_transitions = len(sup.transitions)
        cmd, track = out.command, want.track
        return Frame(
            t_s=m.t_s,
            mode=mode.value,
            phase=sup.phase,
            reason=sup.reason,
            hm_pos_m=m.hm_pos_m,
            hm_rpm=m.hm_rpm,
            td_rpm=m.td_rpm,
            td_angle_rad=m.td_angle_rad,
            td_torque_nm=m.td_torque_nm,
            wob_n=m.wob_n,
            imu_phi=m.imu_phi,
            imu_theta=m.imu_theta,
            imu_psi=m.imu_psi,
            est_pos_i=fix.bit_i,
            est_bit_pos_i=up_the_hole_i(
                fix.bit_i, fix.tangent_i, max(0.0, est.md_m - est.bit_md_m)
            ),
            est_euler=est.x[3:6].copy(),
            est_inc_rad=inc,
            est_az_rad=az,
            est_md_m=est.md_m,
            est_bit_md_m=est.bit_md_m,
            est_rop_m_s=est.rop_m_s,
            est_bias=est.bias,
            est_pos_var_m2=float(np.add.reduce(est.p_diag[0:3])),  # `.sum()`'s own reduction
            on_bottom=est.on_bottom,
            cmd_td_rpm=cmd.td_rpm,
            cmd_hm_rpm=cmd.hm_rpm,
            cmd_motor_on=cmd.motor_on,
            slide_fraction=out.slide_fraction,
            sliding=out.sliding,
            dls_required_rad_m=out.dls_required_rad_m,
            solve_time_s=out.solve_time_s,
            ctrl_status=out.status,
            fallback=out.fallback,
            phi_ref=want.phi_ref,
            ref_pos_i=None if track is None else track.ref_i,
            aim_pos_i=want.aim_i,
            cross_track_m=None if track is None else track.cross_track_m,
            next_target=floor.next_target,
            bent_angle_rad=params.alpha_rad,
            bha_dls_rad_m=params.dls_rad_m,
            guidance=floor.estimate,
            guidance_truth=floor.truth,
            guidance_survey=floor.survey,
            est_pos_cov_i=None if est.p is None else est.pos_cov_i_parts,
            est_euler_cov=est.euler_cov_parts,
            est_acc_bias=est.acc_bias,
            est_roll_bias_rad=est.mag_bias_rad,
            hits=floor.hits,
            survey_stage=sup.survey_stage,
            survey_count=len(self.surveys.log),
            safety_count=sup.safety_count,
            truth=None if truth is None else truth_record(truth, fix.true_bit_i),
            shadow=shadow,
            transitions=transitions,
            survey=booked,
            targets_passed=passed,
        )

    def _fire_events(self, depth_m: float) -> None:
        """The scenario's rig-floor events that are due (at a time, or at a bit TVD while
        drilling)."""
        for ev in self.events.due(self.t, depth_m, self.supervisor.mode):
            if ev.action == "jam":
                self.jam()
            elif ev.action == "solver_failure" and hasattr(self.directional, "inject_failure"):
                self.directional.inject_failure(ev.duration_s or 10.0)

    # ------------------------------------------------------------------ whole run
    def run(
        self, progress: Callable[[float, str], None] | None = None, headless: bool = False
    ) -> RunResult:
        """Drill the whole operation (or until max_sim_time_s); the recorder's result.

        `headless` (sweeps, nobody watching): the per-tick work nobody reads is skipped — the
        rig-floor guidance refresh and the Frames of ticks without events — with the same
        summary (tested); the result then holds only the Frames of ticks with events and the
        last one, so `rows` is no time series.
        """
        wall0 = time.perf_counter()
        record = RunRecorder(self.info)
        last_report = -1e9
        done = self.done
        while not done:
            f, fix = self._tick(headless)
            if f is None:  # headless, a tick without events: never the last one (`_tick`)
                record.add_positions(fix.bit_i, fix.true_bit_i)
            else:
                record.add(f)
                done = f.terminated or f.truncated  # `self.done` as the tick left it
            if progress is not None:
                t, mode = (self.t, self.supervisor.mode.value) if f is None else (f.t_s, f.mode)
                if t - last_report >= 10.0:
                    last_report = t
                    progress(t, mode)
        return record.result(time.perf_counter() - wall0)


def _imu_kernel(source: Source) -> str | None:
    """Which path reads a simulated thesis-mode IMU ("numba" or "python"); None otherwise."""
    imu = getattr(source, "imu", None)
    return imu.kernel if imu is not None and imu.cfg.imu_mode == "thesis" else None


def up_the_hole_i(bit_i: np.ndarray, tangent_i: np.ndarray, off_m: float) -> np.ndarray:
    """The point `off_m` (m) up the hole from `bit_i` along the unit `tangent_i` ({I}, m):
    `bit_i − off_m·tangent_i`, the same elementwise products and differences over floats."""
    bx, by, bz = bit_i.tolist()
    tx, ty, tz = tangent_i.tolist()
    return np.array((bx - off_m * tx, by - off_m * ty, bz - off_m * tz))


def truth_record(truth: PlantState, bit_i: np.ndarray) -> TruthRecord:
    """The Frame's truth from the simulated rig's state (`bit_i`: its bit in {I}, m)."""
    return TruthRecord(
        pos_i=bit_i,
        euler=truth.x[3:6].copy(),
        wob_n=truth.x[6],
        rop_m_s=truth.rop_m_s,
        p_hm_m=truth.p_hm_m,
        l_drilled_m=truth.l_drilled_m,
        jammed=bool(truth.jammed),
    )
