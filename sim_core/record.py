"""The run's record, built from Frames alone: paths, transitions, survey stations, summary.

`RunInfo` is the typed information a run starts with (scenario, seed, targets, reference path,
BHA, where the measurements come from). `RunRecorder` takes the run's Frames one by one — from a
live twin, a connected rig, a socket or a file — and keeps what the edges need: the true and
estimated paths, the supervisor's transitions, the survey log, the guidance recorded at each
target's depth, and the summary. `RunResult` is a finished (or stopped) run: info, Frames and
record. Nothing here reads the twin's parts, so a recording replays through the same code.

Frames and paths in {I} (x north, y east, z down, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_core.config import Scenario
from sim_core.consistency import self_grade
from sim_core.frames import tangent_from_inclination_azimuth
from sim_core.planning import ReferencePath
from sim_core.scoring import horizontal_miss_at_tvd, target_errors
from sim_core.supervisor import Mode, Transition
from sim_core.survey_mode import SurveyLog
from sim_core.telemetry import Frame, TargetPassed, flatten, sym3_matrix


@dataclass(frozen=True)
class RunInfo:
    """What a run starts with; the edges read this, the Frames and the record — nothing else.

    `source` says where the measurements come from: "simulation" (the twin's own simulated rig,
    truth known), or a connected rig's or a recording's name.
    """

    scenario: Scenario
    seed: int
    targets_i: np.ndarray  # (n, 3) targets in {I}, m, by increasing depth
    path: ReferencePath  # the reference path from the kick-off
    bent_angle_rad: float  # α at the start (a circle path may set it)
    bha_dls_rad_m: float  # 2α/(L1+L2) at the start
    sensor_offset_m: float  # survey sensor behind the bit, m
    source: str = "simulation"
    plant_kernel: str | None = None  # the simulated plant's Euler step: "numba" or "python"
    estimator_kernel: str | None = None  # the EKF step: "numba", "casadi" or "filterpy"
    imu_kernel: str | None = None  # the simulated thesis-mode IMU's reading: "numba", "python"
    # the directional controller's solver path: "numba" (the NMPC's compiled kernels) or
    # "casadi" (the pure path); None for a controller without one (the PID)
    controller_kernel: str | None = None

    @property
    def dt_s(self) -> float:
        return self.scenario.dt_s

    @property
    def name(self) -> str:
        return self.scenario.name


class RunRecorder:
    """Builds the run's record from its Frames (`add` each one, in order)."""

    def __init__(self, info: RunInfo):
        self.info = info
        self.frames: list[Frame] = []
        self.transitions: list[Transition] = []
        self.survey_log = SurveyLog()
        self.targets_passed: list[TargetPassed] = []
        self.fallbacks = 0
        self._true: list[np.ndarray] = []
        self._est: list[np.ndarray] = []

    def add(self, frame: Frame) -> None:
        self.frames.append(frame)
        self._est.append(frame.est_pos_i)
        if frame.truth is not None:
            self._true.append(frame.truth.pos_i)
        if frame.transitions:
            self.transitions.extend(frame.transitions)
        if frame.survey is not None:
            self.survey_log.add(frame.survey)
        if frame.targets_passed:
            self.targets_passed.extend(frame.targets_passed)
        if frame.fallback:
            self.fallbacks += 1

    def add_positions(self, est_pos_i: np.ndarray, true_pos_i: np.ndarray | None) -> None:
        """A tick of a headless run whose Frame nobody reads: only the bit positions (the
        scores' paths); the ticks with events come as whole Frames (`add`)."""
        self._est.append(est_pos_i)
        if true_pos_i is not None:
            self._true.append(true_pos_i)

    def extend(self, frames) -> RunRecorder:
        for f in frames:
            self.add(f)
        return self

    # ------------------------------------------------------------------ read-outs
    @property
    def last(self) -> Frame | None:
        return self.frames[-1] if self.frames else None

    @property
    def true_path_i(self) -> np.ndarray:
        """(N, 3) true bit positions, one per Frame (empty without truth)."""
        return np.array(self._true) if self._true else np.zeros((0, 3))

    @property
    def est_path_i(self) -> np.ndarray:
        """(N, 3) estimated bit positions, one per Frame."""
        return np.array(self._est) if self._est else np.zeros((0, 3))

    @property
    def t_end_s(self) -> float:
        """Simulated time the Frames cover: the end of the last tick, s."""
        f = self.last
        return 0.0 if f is None else f.t_s + self.info.dt_s

    def result(self, wall_s: float = 0.0) -> RunResult:
        return RunResult(self.summary(wall_s), self.info, self)

    def summary(self, wall_s: float = 0.0) -> dict:
        """The run's summary so far: scores, per-target misses, states, transitions, surveys."""
        info, sc, last = self.info, self.info.scenario, self.last
        t_end = self.t_end_s
        tp, ep = self.true_path_i, self.est_path_i
        targets = info.targets_i
        durations: dict[str, float] = {}
        marks = [(0.0, Mode.TAG_ROCK.value)] + [(tr.t_s, tr.to_mode) for tr in self.transitions]
        for (t0, name), (t1, _) in zip(marks, marks[1:] + [(t_end, "")], strict=True):
            durations[name] = durations.get(name, 0.0) + (t1 - t0)
        err_a = target_errors(tp, targets) if len(tp) else []
        err_e = target_errors(ep, targets) if len(ep) else []
        hmiss = [horizontal_miss_at_tvd(tp, t) for t in targets] if len(tp) else []
        final_mode = Mode.TAG_ROCK.value if last is None else last.mode
        alpha = info.bent_angle_rad if last is None else last.bent_angle_rad
        dls = info.bha_dls_rad_m if last is None else last.bha_dls_rad_m
        terminated = bool(last is not None and last.terminated)
        truncated = bool(last is not None and last.truncated)
        return {
            "scenario": sc.name,
            "source": info.source,
            "plant_kernel": info.plant_kernel,
            "estimator_kernel": info.estimator_kernel,
            "imu_kernel": info.imu_kernel,
            "controller_kernel": info.controller_kernel,
            "seed": info.seed,
            "controller": sc.controller.kind,
            "steering": sc.controller.steering,
            "path_method": sc.path.method,
            "bent_angle_deg": math.degrees(alpha),
            "bha_dls_deg_m": math.degrees(dls),
            "targets": targets.tolist(),
            "finished": final_mode == Mode.FINISHED.value,
            "terminated": terminated,
            "truncated": truncated,
            "end": run_end(final_mode, terminated, truncated),
            "final_mode": final_mode,
            "score_actual": float(sum(err_a)) if err_a else None,
            "score_estimated": float(sum(err_e)) if err_e else None,
            "target_errors_actual": err_a,
            "target_errors_estimated": err_e,
            "horizontal_miss_at_tvd_actual": hmiss,
            "sim_time_s": t_end,
            "wall_time_s": wall_s,
            "realtime_factor": t_end / wall_s if wall_s > 0 else None,
            "state_durations": durations,
            "transitions": [tr.as_dict() for tr in self.transitions],
            "safety_sequences": 0 if last is None else last.safety_count,
            "fallbacks": self.fallbacks,
            "path_warnings": list(info.path.warnings),
            "path_length_m": info.path.length_m,
            "guidance_at_targets": [e.as_dict() for e in self.targets_passed],
            "survey": self._survey_summary(tp),
            "hit_probability": self._hits(),
            "self_grade": self._self_grade(tp, err_a),
        }

    def _hits(self) -> list[dict]:
        """Per target: the final hit probabilities (at its depth) or the latest forecast."""
        final = {e.target: e.hit for e in self.targets_passed if e.hit is not None}
        last = self.last
        latest = {} if last is None else {h.index: h for h in last.hits}
        out = []
        for k in range(len(self.info.targets_i)):
            h = final.get(k, latest.get(k))
            if h is not None:
                out.append(h.as_dict())
        return out

    def _self_grade(self, true_path_i: np.ndarray, true_misses: list[float]) -> dict | None:
        """In simulation: NEES of the final bit position and the hit calls against the truth."""
        last = self.last
        if last is None or not len(true_path_i) or last.est_pos_cov_i is None:
            return None
        hit = self.info.scenario.hit
        hits = [e.hit.as_dict() for e in self.targets_passed if e.hit is not None]
        return self_grade(
            last.est_pos_i,
            sym3_matrix(last.est_pos_cov_i),
            true_path_i[-1],
            hits,
            true_misses,
            (hit.scoring_radius_m, hit.user_radius_m),
        )

    def _survey_summary(self, true_path_i: np.ndarray) -> dict:
        """Survey count and quality; in simulation, the survey's bit position against the truth."""
        log, last = self.survey_log, self.last
        recs = log.records
        out = {
            "interval_m": self.info.scenario.operation.survey_interval_m,
            "sensor_offset_m": self.info.sensor_offset_m,
            "stations": len(log),
            "taken": len(recs),
            "failed_qc": sum(1 for r in recs if not r.qualified),
            "retakes": sum(r.retakes for r in recs),
            "bit_error_actual_m": None,
        }
        if len(log) and last is not None:
            p, _ = log.projected_to_bit(last.est_md_m, hole_tangent_i(last))
            out["bit_projected_i"] = p.tolist()
            if len(true_path_i):
                out["bit_error_actual_m"] = float(np.linalg.norm(p - true_path_i[-1]))
        return out


def run_end(final_mode: str, terminated: bool, truncated: bool) -> str:
    """How the run stands: finished, aborted, stopped at the time limit, or still running."""
    if final_mode == Mode.FINISHED.value:
        return "finished"
    if terminated:
        return "aborted"
    return "time limit" if truncated else "running"


def hole_tangent_i(frame: Frame) -> np.ndarray:
    """Unit hole direction in {I} from a Frame's estimated inclination and azimuth."""
    return tangent_from_inclination_azimuth(frame.est_inc_rad, frame.est_az_rad)


@dataclass
class RunResult:
    """A run that ended or stopped: its summary, information and record (with the Frames)."""

    summary: dict
    info: RunInfo = field(repr=False)
    record: RunRecorder = field(repr=False)

    @property
    def frames(self) -> list[Frame]:
        return self.record.frames

    @property
    def rows(self) -> list[dict]:
        """One flat time-series row per Frame (`telemetry.flatten`)."""
        return [flatten(f) for f in self.record.frames]

    @property
    def path(self) -> ReferencePath:
        return self.info.path

    @property
    def scenario(self) -> Scenario:
        return self.info.scenario

    @property
    def true_path_i(self) -> np.ndarray:
        return self.record.true_path_i

    @property
    def est_path_i(self) -> np.ndarray:
        return self.record.est_path_i

    @property
    def survey(self) -> SurveyLog:
        return self.record.survey_log
