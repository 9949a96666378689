"""Rig-floor actions a scenario injects into its run (`events:`), at a time or at a bit depth."""

from __future__ import annotations

from collections.abc import Sequence

from sim_core.config import Event
from sim_core.supervisor import DRILLING_MODES, Mode


class ScenarioEvents:
    """Which of the scenario's events are due; each fires once per run."""

    def __init__(self, events: Sequence[Event]):
        self.events = list(events)
        self.reset()

    def reset(self) -> None:
        self.fired: set[int] = set()

    @property
    def pending(self) -> bool:
        """Some event has not fired yet (the loop asks `due` only then)."""
        return len(self.fired) < len(self.events)

    def due(self, t_s: float, depth_m: float, mode: Mode) -> list[Event]:
        """Events due now: `at_time_s` reached, or `at_depth_m` (bit TVD in {I}, m) reached
        while drilling."""
        out = []
        for k, ev in enumerate(self.events):
            if k in self.fired:
                continue
            hit = (ev.at_time_s is not None and t_s >= ev.at_time_s) or (
                ev.at_depth_m is not None and depth_m >= ev.at_depth_m and mode in DRILLING_MODES
            )
            if hit:
                self.fired.add(k)
                out.append(ev)
        return out
