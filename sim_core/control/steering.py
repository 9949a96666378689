"""The reference step of the loop: where on the path to aim, and what that asks of the BHA.

Every `controller.reference_period_s` (the tool-face loop runs every tick in between) the
tracker moves the reference point along the path (SPEC §6, lookahead growing with the
cross-track error), the aim point is taken (the lookahead point, or the next target once it is
nearer than twice the lookahead with `target_aim`), and the single constant-curvature arc from
the estimated bit through the aim point gives the build needed and the tool-face reference φ_r
(directional_pid.steering_demand). Between updates the same φ_r is taken on the turn nearest the
roll now. Positions in {I}, m; angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.config import Scenario
from sim_core.control.directional_pid import steering_demand
from sim_core.estimation import Estimate
from sim_core.frames import norm, unwrap_near
from sim_core.navigation import Fix
from sim_core.planning import ReferencePath, ReferenceTracker, TrackPoint


@dataclass(frozen=True, slots=True)
class Demand:
    """What the reference asks for this tick (all None/0 before the directional phase)."""

    track: TrackPoint | None = None
    aim_i: np.ndarray | None = None
    dls_required_rad_m: float = 0.0
    phi_ref: float | None = None  # unwrapped near the estimated roll

    def orient_error(self, est: Estimate) -> float:
        """φ_r − φ (0 without a reference), rad."""
        return 0.0 if self.phi_ref is None else self.phi_ref - est.x[3]


NO_DEMAND = Demand()


class Steering:
    """Periodic reference tracking and steering demand (see the module docstring)."""

    def __init__(self, sc: Scenario, path: ReferencePath, targets_i: np.ndarray):
        self.cfg = sc.controller
        self.targets_i = targets_i
        self.tracker = ReferenceTracker(path, lookahead_m=self.cfg.lookahead_m)
        self.reset()

    def reset(self) -> None:
        self.tracker.reset()
        self._last: Demand | None = None
        self._out: Demand | None = None  # the last Demand handed out (phi_ref unwrapped)
        self._due = -math.inf

    def demand(self, t_s: float, phase: str, fix: Fix, est: Estimate, next_target: int) -> Demand:
        if phase != "directional":
            return NO_DEMAND
        if self._last is None or t_s >= self._due:
            track = self.tracker.update(fix.bit_i)
            aim = track.ref_i
            if self.cfg.target_aim and next_target < len(self.targets_i):
                tgt = self.targets_i[next_target]
                if norm(tgt - fix.bit_i) < 2.0 * self.cfg.lookahead_m:
                    aim = tgt
            dls_req, phi_ref = steering_demand(fix.bit_i, fix.tangent_i, aim, est)
            self._last = Demand(track, aim, dls_req, phi_ref)
            self._due = t_s + self.cfg.reference_period_s - 1e-9
        last = self._last
        if last.phi_ref is None:
            return last
        # the roll as a float: rounding a numpy scalar costs ~20× a float's (the same integer)
        phi_ref = unwrap_near(last.phi_ref, float(est.x[3]))
        out = self._out
        if out is None or out.track is not last.track or out.phi_ref != phi_ref:
            # a new Demand only when the reference or its turn changes (a frozen record: the
            # same one serves the ticks in between)
            out = self._out = Demand(last.track, last.aim_i, last.dls_required_rad_m, phi_ref)
        return out
