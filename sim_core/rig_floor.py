"""The rig-floor guidance the rules require (SPEC §9), from what the twin knows.

Three views of the same guidance (DLS required, distance and direction, tool face to set for
every target): from the estimate (the EKF's bit and hole direction), from the truth (simulation
only) and from the last survey station projected to the bit (once there is one). They are
refreshed every GUIDANCE_EVERY ticks; when the estimated bit passes a target's depth (TVD) the
three are recorded for that target and the ones after it (`TargetPassed`, carried by the Frame).
Positions in {I}, m.
"""

from __future__ import annotations

import numpy as np

from sim_core.estimation import Estimate
from sim_core.guidance import TargetGuidance, guidance_for_targets
from sim_core.model import ParamStore
from sim_core.navigation import Fix
from sim_core.survey_mode import SurveyLog, survey_guidance
from sim_core.telemetry import TargetPassed

GUIDANCE_EVERY = 10  # ticks between guidance updates


class RigFloorGuidance:
    """The three guidances and the record at each target's depth (see the module docstring)."""

    def __init__(self, targets_i: np.ndarray, store: ParamStore):
        self.targets_i = targets_i
        self.store = store
        self.reset()

    def reset(self) -> None:
        self.next_target = 0
        self.estimate: list[TargetGuidance] = []
        self.truth: list[TargetGuidance] = []
        self.survey: list[TargetGuidance] = []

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
        entry = TargetPassed(
            target=k,
            t_s=t_s,
            md_m=est.md_m,
            estimate=guidance_for_targets(fix.bit_i, fix.tangent_i, targets, dls)[k:],
        )
        if fix.true_bit_i is not None:
            entry.truth = guidance_for_targets(fix.true_bit_i, fix.true_tangent_i, targets, dls)[k:]
        if len(log):
            entry.survey = survey_guidance(log, est, fix.tangent_i, targets, dls)[k:]
        return entry

    def update(self, tick: int, est: Estimate, fix: Fix, log: SurveyLog) -> None:
        """Refresh the three guidances every GUIDANCE_EVERY ticks."""
        if tick % GUIDANCE_EVERY:
            return
        dls = self.store.params.dls_rad_m
        self.estimate = guidance_for_targets(fix.bit_i, fix.tangent_i, self.targets_i, dls)
        if fix.true_bit_i is not None:
            self.truth = guidance_for_targets(
                fix.true_bit_i, fix.true_tangent_i, self.targets_i, dls
            )
        self.survey = survey_guidance(log, est, fix.tangent_i, self.targets_i, dls)
