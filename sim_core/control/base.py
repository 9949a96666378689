"""One interface for every controller: the supervisor's mode, the estimate and the reference in,
top-drive and hoisting-motor commands out (SPEC §7)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim_core.config import Scenario
from sim_core.estimation import Estimate
from sim_core.navigation import Fix
from sim_core.planning.path import ReferencePath
from sim_core.planning.tracker import TrackPoint
from sim_core.plant import Command
from sim_core.sensors import Measurement
from sim_core.supervisor import Mode


@dataclass
class ControlContext:
    """Everything a controller may read this tick (frames: {I} unless named _c)."""

    t_s: float
    dt_s: float
    mode: Mode
    phase: str  # "vertical" or "directional"
    entered: bool  # first tick of this mode: reset integrators
    est: Estimate
    meas: Measurement
    scenario: Scenario
    hoist_target_m: float
    phi_ref: float | None  # tool-face reference (rad), unwrapped near the estimate
    dls_required_rad_m: float  # curvature of the arc from the bit through the aim point
    track: TrackPoint | None  # reference on the path (lookahead point)
    fix: Fix  # the bit's navigation (`bit_i`, `tangent_i` below read it)
    aim_i: np.ndarray | None  # the point the steering aims at ({I})
    targets_i: np.ndarray  # (n, 3)
    next_target: int  # index of the first target not yet passed
    path: ReferencePath | None = None  # the reference path the tracker follows

    @property
    def bit_i(self) -> np.ndarray:
        """The estimated bit position (3,) in {I}, m."""
        return self.fix.bit_i

    @property
    def tangent_i(self) -> np.ndarray:
        """The estimated hole direction (3,) in {I} (worked out when first read)."""
        return self.fix.tangent_i


@dataclass(slots=True)  # one a tick: slots make it cheaper to build
class ControlOutput:
    command: Command
    slide_fraction: float = 1.0  # share of MD spent sliding (1: always sliding)
    sliding: bool = True
    dls_required_rad_m: float = 0.0
    solve_time_s: float = 0.0
    status: str = ""
    fallback: bool = False


class DirectionalController(Protocol):
    """Steers in DIRECTIONAL_DRILLING; the simple-operation PIDs run every other mode."""

    name: str

    def reset(self) -> None: ...

    def step(self, ctx: ControlContext) -> ControlOutput: ...
