"""Play a run back from its Frames: the same step verb as a Twin, so every edge (the live
session, the scene, the deliverables) runs from a recording as it does from a live twin.

`FramePlayer(info, frames)` yields the Frames in order; rig-floor actions that need a rig
(jam drilling, fitting a bent sub) are refused with the reason (`ActionRefused`).
"""

from __future__ import annotations

from collections.abc import Sequence

from sim_core.record import RunInfo
from sim_core.telemetry import Frame


class ActionRefused(Exception):
    """A rig-floor action that this kind of run cannot take (the message says why)."""


class FramePlayer:
    """A recorded run as a source of Frames (`step()`, `done`, `info`)."""

    def __init__(self, info: RunInfo, frames: Sequence[Frame]):
        self.info = info
        self.frames = list(frames)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.index = 0
        self.last_frame: Frame | None = None

    @property
    def seed(self) -> int:
        return self.info.seed

    @property
    def t(self) -> float:
        """Simulated time of the next Frame (the end of the last one played), s."""
        if self.last_frame is None:
            return 0.0
        return self.last_frame.t_s + self.info.dt_s

    @property
    def done(self) -> bool:
        return self.index >= len(self.frames)

    def step(self) -> Frame:
        """The next recorded Frame (IndexError past the end)."""
        frame = self.frames[self.index]
        self.index += 1
        self.last_frame = frame
        return frame

    def jam(self) -> None:
        raise ActionRefused("jam drilling: this run is a recording, not a rig")

    def set_bent_angle(self, bent_angle_deg: float) -> None:
        raise ActionRefused("bent angle: this run is a recording; the BHA cannot be changed")
