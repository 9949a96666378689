"""The drilling state machine and its safety sequences (SPEC §5; thesis §6.3, §7.6).

Vertical phase:    TAG_ROCK → HOIST_UP → INITIALIZE → VERTICAL_DRILLING → VERTICAL_TERMINATE
Directional phase: ORIENT_BIT → TAG_ROCK → HOIST_UP → INITIALIZE → DIRECTIONAL_DRILLING
                   → DIRECTIONAL_TERMINATE → FINISHED
Safety sequence:   while drilling, ROP below a threshold (on bottom), WOB or torque above the
                   operation's limits, WOB above the pipe's buckling limit or TD torque above its
                   twist-off limit at the estimated bit's horizontal displacement (`mechanics`)
                   → HOIST_UP → (directional: ORIENT_BIT) → TAG_ROCK → HOIST_UP → INITIALIZE →
                   back to drilling.
Survey mode (Drillbotics rule; SPEC §5), when `survey_interval_m` is set: every interval of the
surveyed measured depth while drilling → SURVEY [pickup: lift the bit `survey_pickup_m` off
bottom → settle: hold still → measure: the twin averages the IMU] → back to the same drilling
mode; a survey at the kick-off (pilot bottom) before VERTICAL_TERMINATE, and a last one at total
depth before DIRECTIONAL_TERMINATE (`survey_at_td`). The surveyed MD is the hole MD in the
rotary-drilled vertical pilot and the hole MD less the sensor offset in the directional phase
(`survey_mode` explains why). A survey that fails quality control is re-measured
(`retake_survey`, up to `survey_max_retakes`).

The sequence ahead is a queue of modes: each mode's exit pops the next one, so the normal
operation and the safety sequences are the same mechanism. Every transition is logged with its
time and reason. The supervisor decides on what the rig knows (measurements and the estimate).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from sim_core.config import OperationConfig
from sim_core.estimation import Estimate
from sim_core.frames import control_to_inertial_xyz
from sim_core.mechanics import DrillStringLimits, horizontal_displacement_m
from sim_core.sensors import Measurement
from sim_core.units import m_s_to_cm_min


class Mode(StrEnum):
    TAG_ROCK = "TAG_ROCK"
    HOIST_UP = "HOIST_UP"
    INITIALIZE = "INITIALIZE"
    VERTICAL_DRILLING = "VERTICAL_DRILLING"
    VERTICAL_TERMINATE = "VERTICAL_TERMINATE"
    ORIENT_BIT = "ORIENT_BIT"
    DIRECTIONAL_DRILLING = "DIRECTIONAL_DRILLING"
    DIRECTIONAL_TERMINATE = "DIRECTIONAL_TERMINATE"
    SURVEY = "SURVEY"
    FINISHED = "FINISHED"
    ABORTED = "ABORTED"


DRILLING_MODES = (Mode.VERTICAL_DRILLING, Mode.DIRECTIONAL_DRILLING)
HOISTING_MODES = (Mode.HOIST_UP, Mode.VERTICAL_TERMINATE, Mode.DIRECTIONAL_TERMINATE)
END_MODES = (Mode.FINISHED, Mode.ABORTED)


@dataclass(frozen=True)
class Transition:
    t_s: float
    from_mode: str
    to_mode: str
    reason: str

    def as_dict(self) -> dict:
        return {"t": self.t_s, "from": self.from_mode, "to": self.to_mode, "reason": self.reason}


class Supervisor:
    """Decides the rig's mode each tick; `step(...)` returns the mode to run now."""

    def __init__(
        self,
        op: OperationConfig,
        final_depth_m: float,
        rop_nominal_m_s: float,
        td_vertical_rpm: float,
        spinup_s: float,
        survey_offset_m: float = 0.0,
        drillstring: DrillStringLimits | None = None,
    ):
        """`drillstring`: the pipe's limits (None: only the operation's WOB and torque limits)."""
        self.op = op
        self.drillstring = drillstring
        self.survey_offset_m = survey_offset_m
        self.final_depth_m = final_depth_m
        self.rop_nominal = rop_nominal_m_s
        self.td_vertical_rpm = td_vertical_rpm
        self.spinup_s = spinup_s
        self.reset()

    def reset(self) -> None:
        self.mode = Mode.TAG_ROCK
        self.phase = "vertical"
        self.reason = "start: lower the bit onto the rock"
        self.queue: list[Mode] = [Mode.HOIST_UP, Mode.INITIALIZE, Mode.VERTICAL_DRILLING]
        self.transitions: list[Transition] = []
        self.mode_start_s = 0.0
        self.entered = True
        self.hoist_target_m = 0.0
        self.safety_count = 0
        self.on_bottom_since: float | None = None
        self.low_rop_since: float | None = None
        self.orient_ok_since: float | None = None
        self._entry_pending = True
        interval = self.op.survey_interval_m
        self.next_survey_md: float | None = interval  # sensor MD of the next station
        self.survey_stage: str | None = None  # "pickup", "settle", "measure" while in SURVEY
        self.survey_stage_start_s = 0.0
        self.survey_ready = False  # True on the tick a survey's measuring window closes
        self.survey_count = 0
        self.survey_retakes = 0

    # ------------------------------------------------------------------ transitions
    def _go(self, t: float, to: Mode, reason: str) -> None:
        self.transitions.append(Transition(t, self.mode.value, to.value, reason))
        self.mode = to
        self.reason = reason
        self.mode_start_s = t
        self._entry_pending = True
        self.on_bottom_since = None
        self.low_rop_since = None
        self.orient_ok_since = None

    def _next(self, t: float, reason: str) -> None:
        to = self.queue.pop(0) if self.queue else Mode.FINISHED
        self._go(t, to, reason)

    def _enter(self, m: Measurement, est: Estimate | None = None) -> None:
        """Latch what a mode needs when it starts (hoist targets).

        Lifts are measured from the bit, not the hoist: on bottom the load cell's spring is
        compressed by P_wob/K_wc, so the bit clears the rock by the full height only then.
        """
        bit_md = m.hm_pos_m if est is None else min(m.hm_pos_m, est.bit_md_m)
        if self.mode == Mode.HOIST_UP:
            self.hoist_target_m = bit_md - self.op.hoist_height_m
        elif self.mode == Mode.VERTICAL_TERMINATE:
            self.hoist_target_m = bit_md - self.op.vertical_terminate_hoist_m
        elif self.mode == Mode.DIRECTIONAL_TERMINATE:
            self.hoist_target_m = bit_md - self.op.terminate_lift_m
        elif self.mode == Mode.SURVEY:
            self.hoist_target_m = bit_md - self.op.survey_pickup_m
            self.survey_stage = "pickup"
            self.survey_retakes = 0

    def safety(self, t: float, reason: str) -> None:
        """Start the safety sequence (also the rig-floor 'stop and recover' action)."""
        self.safety_count += 1
        if self.safety_count > self.op.max_safety_sequences:
            self.queue = []
            self._go(
                t,
                Mode.ABORTED,
                f"gave up after {self.op.max_safety_sequences} safety sequences: {reason}",
            )
            return
        drill = Mode.DIRECTIONAL_DRILLING if self.phase == "directional" else Mode.VERTICAL_DRILLING
        seq = [Mode.ORIENT_BIT] if self.phase == "directional" else []
        self.queue = seq + [Mode.TAG_ROCK, Mode.HOIST_UP, Mode.INITIALIZE, drill]
        self._go(t, Mode.HOIST_UP, "safety: " + reason)

    # ------------------------------------------------------------------ the tick
    def step(
        self, t: float, m: Measurement, est: Estimate, orient_error_rad: float | None = None
    ) -> Mode:
        """Advance the state machine with this tick's measurement and estimate."""
        self.entered = self._entry_pending
        self.survey_ready = False
        if self._entry_pending:
            self._enter(m, est)
            self._entry_pending = False
        op = self.op
        mode = self.mode

        # the drilling modes first: they are most of the ticks, and each `Mode.X` looked up
        # costs ~0.2 µs on Python 3.11 (EnumType.__getattr__); the tuples' `in` does not
        if mode in DRILLING_MODES:
            self._check_drilling(t, m, est)
        elif mode in HOISTING_MODES:
            if m.hm_pos_m <= self.hoist_target_m:
                if mode == Mode.VERTICAL_TERMINATE:
                    self.phase = "directional"
                self._next(t, f"hoisted to {m.hm_pos_m:.3f} m")
        elif mode == Mode.TAG_ROCK:
            if m.wob_n > op.t_tag_n:
                self._next(t, f"tagged rock: WOB {m.wob_n:.1f} N > {op.t_tag_n:.0f} N")
        elif mode == Mode.INITIALIZE:
            elapsed = t - self.mode_start_s
            td_ok = self.phase == "directional" or abs(m.td_rpm - self.td_vertical_rpm) <= max(
                1.0, 0.05 * abs(self.td_vertical_rpm)
            )
            if elapsed >= self.spinup_s and td_ok:
                self._next(t, f"motors up to speed after {elapsed:.1f} s")
        elif mode == Mode.ORIENT_BIT:
            ok = orient_error_rad is not None and abs(orient_error_rad) < op.orient_tolerance_rad
            if ok:
                if self.orient_ok_since is None:
                    self.orient_ok_since = t
                if t - self.orient_ok_since >= op.orient_settle_s:
                    self._next(t, f"tool face within {abs(orient_error_rad):.3f} rad of reference")
            else:
                self.orient_ok_since = None
        elif mode == Mode.SURVEY:
            self._survey(t, m)
        if self.survey_stage is not None and self.mode != Mode.SURVEY:
            self.survey_stage = None
        return self.mode

    # ------------------------------------------------------------------ survey mode
    def _survey_stage(self, t: float, stage: str) -> None:
        self.survey_stage = stage
        self.survey_stage_start_s = t

    def _survey(self, t: float, m: Measurement) -> None:
        op = self.op
        stage = self.survey_stage
        if stage == "pickup":
            if m.hm_pos_m <= self.hoist_target_m:
                self._survey_stage(t, "settle")
        elif stage == "settle":
            if t - self.survey_stage_start_s >= op.survey_settle_s:
                self._survey_stage(t, "measure")
        elif stage == "measure":
            if t - self.survey_stage_start_s >= op.survey_average_s:
                self.survey_ready = True
                self._survey_stage(t, "done")
        elif stage == "done":
            self.survey_count += 1
            self._next(t, f"survey {self.survey_count} taken")

    def retake_survey(self, t: float, reason: str) -> bool:
        """Measure the survey again (after a failed quality check); False when out of retakes."""
        if self.mode != Mode.SURVEY or self.survey_retakes >= self.op.survey_max_retakes:
            return False
        self.survey_retakes += 1
        self.transitions.append(
            Transition(t, Mode.SURVEY.value, Mode.SURVEY.value, f"survey retaken: {reason}")
        )
        self._survey_stage(t, "settle")
        return True

    def sensor_offset(self) -> float:
        """How far behind the bit a survey taken now reads the hole (0 in the vertical pilot)."""
        return 0.0 if self.phase == "vertical" else self.survey_offset_m

    def _survey_due(self, est: Estimate) -> bool:
        if self.next_survey_md is None:
            return False
        sensor_md = est.md_m - self.sensor_offset()
        if sensor_md < self.next_survey_md:
            return False
        interval = self.op.survey_interval_m
        while self.next_survey_md <= sensor_md:
            self.next_survey_md += interval
        return True

    def _pipe_limit(self, t: float, m: Measurement, est: Estimate) -> bool:
        """Measured WOB above buckling or TD torque above twist-off at the estimated bit's
        horizontal displacement → safety sequence; True if one tripped."""
        if self.drillstring is None:
            return False
        h = horizontal_displacement_m(control_to_inertial_xyz(*est.x[0:3].tolist()))
        check = self.drillstring.exceeded(m.wob_n, m.td_torque_nm, h)
        if check is None:
            return False
        self.safety(t, check.message())
        return True

    def _check_drilling(self, t: float, m: Measurement, est: Estimate) -> None:
        op = self.op
        depth = est.x[0]  # TVD of the bit in {I} is x_c
        vertical = self.mode == Mode.VERTICAL_DRILLING  # else directional (called in both only)
        if vertical and depth >= op.pilot_depth_m:
            self.queue = [
                Mode.ORIENT_BIT,
                Mode.TAG_ROCK,
                Mode.HOIST_UP,
                Mode.INITIALIZE,
                Mode.DIRECTIONAL_DRILLING,
            ]
            reason = f"pilot hole at {depth:.4f} m ≥ {op.pilot_depth_m:.4f} m"
            if self.next_survey_md is not None:
                self.queue = [Mode.VERTICAL_TERMINATE] + self.queue
                self._go(t, Mode.SURVEY, reason + ": survey at the kick-off")
            else:
                self._go(t, Mode.VERTICAL_TERMINATE, reason)
            return
        if not vertical and depth >= self.final_depth_m:
            reason = f"bit at {depth:.4f} m ≥ last target depth {self.final_depth_m:.4f} m"
            if self.next_survey_md is not None and op.survey_at_td:
                self.queue = [Mode.DIRECTIONAL_TERMINATE, Mode.FINISHED]
                self._go(t, Mode.SURVEY, reason + ": survey at total depth")
            else:
                self.queue = [Mode.FINISHED]
                self._go(t, Mode.DIRECTIONAL_TERMINATE, reason)
            return
        if self.next_survey_md is not None and self._survey_due(est):
            self.queue = [self.mode] + self.queue
            self._go(
                t,
                Mode.SURVEY,
                f"survey interval: surveyed MD {est.md_m - self.sensor_offset():.4f} m",
            )
            return
        if self._pipe_limit(t, m, est):
            return
        if m.wob_n > op.wob_limit_n:
            self.safety(t, f"WOB {m.wob_n:.1f} N > limit {op.wob_limit_n:.0f} N")
            return
        if abs(m.td_torque_nm) > op.torque_limit_nm:
            self.safety(
                t, f"TD torque {m.td_torque_nm:.2f} N·m > limit {op.torque_limit_nm:.1f} N·m"
            )
            return
        if est.on_bottom:
            if self.on_bottom_since is None:
                self.on_bottom_since = t
        else:
            self.on_bottom_since = None
            self.low_rop_since = None
            return
        if t - self.on_bottom_since < op.rop_low_time_s:
            return
        if est.rop_m_s < op.rop_low_fraction * self.rop_nominal:
            if self.low_rop_since is None:
                self.low_rop_since = t
            if t - self.low_rop_since >= op.rop_low_time_s:
                self.safety(
                    t,
                    f"ROP {m_s_to_cm_min(est.rop_m_s):.2f} cm/min below "
                    f"{m_s_to_cm_min(op.rop_low_fraction * self.rop_nominal):.2f} cm/min",
                )
        else:
            self.low_rop_since = None
