"""The rig-floor guidance the rules require (SPEC §9), from what the twin knows.

Three views of the same guidance (DLS required, distance and direction, tool face to set for
every target): from the estimate (the EKF's bit and hole direction, with its ± from the
estimate's covariance), from the truth (simulation only) and from the last survey station
projected to the bit (once there is one). With them, the probability that the bit passes
within the scoring radius and the user's radius of each remaining target (`hit_probability`):
the estimate's covariance carried along the arc to the target. They are refreshed every
GUIDANCE_EVERY ticks; when the estimated bit passes a target's depth (TVD) the three guidances
are recorded for that target and the ones after it, with that target's final hit probability
(`TargetPassed`, carried by the Frame). Positions in {I}, m.
"""

from __future__ import annotations

import numpy as np

from sim_core.config import Scenario
from sim_core.estimation import Estimate
from sim_core.guidance import TargetGuidance, guidance_for_targets, with_std
from sim_core.hit_probability import ProcessNoise, TargetHit, ball_points, target_hit
from sim_core.model import ParamStore
from sim_core.navigation import Fix, position_direction_cov
from sim_core.survey_mode import SurveyLog, survey_guidance
from sim_core.telemetry import TargetPassed

GUIDANCE_EVERY = 10  # ticks between guidance updates
UNCERTAINTY_EVERY = 50  # ticks between updates of the guidance's ± and the hit forecasts


class RigFloorGuidance:
    """The three guidances, the hit probabilities and the record at each target's depth."""

    def __init__(self, targets_i: np.ndarray, store: ParamStore, scenario: Scenario | None = None):
        self.targets_i = targets_i
        self.store = store
        hit = None if scenario is None else scenario.hit
        self.radii = (0.01905, 0.01) if hit is None else (hit.scoring_radius_m, hit.user_radius_m)
        nz = None if scenario is None else scenario.noise
        self.w_pos = 0.0 if nz is None else nz.w_pos
        self.w_angle = 0.0 if nz is None else nz.w_omega
        self.rop = 1.0e-3 if scenario is None else scenario.rop.nominal_m_s
        ball_points()  # read now rather than as the bit passes a target
        self.reset()

    def reset(self) -> None:
        self.next_target = 0
        self.estimate: list[TargetGuidance] = []
        self.truth: list[TargetGuidance] = []
        self.survey: list[TargetGuidance] = []
        self.hits: list[TargetHit] = []
        self._final: dict[int, TargetHit] = {}
        self._std: list[tuple[float, float]] = []

    def _noise(self, est: Estimate) -> ProcessNoise:
        roll_var = 0.0 if est.p is None else float(est.p[3, 3])
        return ProcessNoise(self.w_pos, self.w_angle, self.rop, roll_var)

    def _hit(
        self, k: int, est: Estimate, fix: Fix, cov: np.ndarray | None, at_depth: bool
    ) -> TargetHit | None:
        if cov is None:
            return None
        return target_hit(
            k,
            fix.bit_i,
            fix.tangent_i,
            cov,
            self.targets_i[k],
            self.store.params.dls_rad_m,
            self._noise(est),
            self.radii,
            at_depth=at_depth,
            end_tvd_m=float(self.targets_i[-1, 2]),  # the well ends at the last target's TVD
        )

    def passed(self, t_s: float, est: Estimate, fix: Fix, log: SurveyLog) -> list[TargetPassed]:
        """Targets whose depth the estimated bit passed this tick, with the guidance then."""
        out: list[TargetPassed] = []
        targets = self.targets_i
        while self.next_target < len(targets) and fix.bit_i[2] > targets[self.next_target, 2]:
            out.append(self._record(self.next_target, t_s, est, fix, log))
            self.next_target += 1
        return out

    def _record(self, k: int, t_s: float, est: Estimate, fix: Fix, log: SurveyLog) -> TargetPassed:
        dls = self.store.params.dls_rad_m
        targets = self.targets_i
        cov = position_direction_cov(est, self.store.params.alpha_rad)
        estimate = guidance_for_targets(fix.bit_i, fix.tangent_i, targets, dls)
        if cov is not None:
            estimate = with_std(estimate, fix.bit_i, fix.tangent_i, cov)
        entry = TargetPassed(target=k, t_s=t_s, md_m=est.md_m, estimate=estimate[k:])
        if fix.true_bit_i is not None:
            entry.truth = guidance_for_targets(fix.true_bit_i, fix.true_tangent_i, targets, dls)[k:]
        if len(log):
            entry.survey = survey_guidance(log, est, fix.tangent_i, targets, dls)[k:]
        hit = self._hit(k, est, fix, cov, at_depth=True)
        if hit is not None:
            self._final[k] = hit
            if k < len(self.hits):  # the Frame shows the final value from now on
                self.hits = [*self.hits[:k], hit, *self.hits[k + 1 :]]
        entry.hit = hit
        return entry

    def update(self, tick: int, est: Estimate, fix: Fix, log: SurveyLog) -> None:
        """Refresh the three guidances every GUIDANCE_EVERY ticks, their ± and the hit
        forecasts every UNCERTAINTY_EVERY ticks."""
        if tick % GUIDANCE_EVERY:
            return
        dls = self.store.params.dls_rad_m
        g = guidance_for_targets(fix.bit_i, fix.tangent_i, self.targets_i, dls)
        fresh = tick % UNCERTAINTY_EVERY == 0
        cov = position_direction_cov(est, self.store.params.alpha_rad) if fresh else None
        if cov is not None:
            g = with_std(g, fix.bit_i, fix.tangent_i, cov)
            self._std = [(x.dls_required_std_rad_m, x.tool_face_std_rad) for x in g]
        elif self._std:
            g = [
                x.with_std(a, b) if x.remaining else x
                for x, (a, b) in zip(g, self._std, strict=True)
            ]
        self.estimate = g
        if fix.true_bit_i is not None:
            self.truth = guidance_for_targets(
                fix.true_bit_i, fix.true_tangent_i, self.targets_i, dls
            )
        self.survey = survey_guidance(log, est, fix.tangent_i, self.targets_i, dls)
        if cov is not None:
            self.hits = [
                self._final[k] if k in self._final else self._hit(k, est, fix, cov, False)
                for k in range(len(self.targets_i))
            ]
