"""Play a run back from its Frames: the same step verb as a Twin, so every edge (the live
session, the scene, the deliverables) runs from a recording as it does from a live twin.

`FramePlayer(info, frames)` yields the Frames in order and can seek (`seek(t_s)`: the next
`step()` gives the first Frame at or after t_s); rig-floor actions that need a rig (jam
drilling, fitting a bent sub) are refused with the reason (`ActionRefused`).
"""

from __future__ import annotations

import bisect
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

    @property
    def start_s(self) -> float:
        """Simulated time of the first recorded Frame, s (0 without Frames)."""
        return float(self.frames[0].t_s) if self.frames else 0.0

    @property
    def end_s(self) -> float:
        """Simulated time of the last recorded Frame, s (0 without Frames)."""
        return float(self.frames[-1].t_s) if self.frames else 0.0

    def seek(self, t_s: float) -> list[Frame]:
        """Go to simulated time `t_s`, s: the next `step()` gives the first Frame at or after
        it. Returns the Frames before it (what a display shows as already played)."""
        times = [f.t_s for f in self.frames]
        self.index = bisect.bisect_left(times, t_s - 1e-9)
        self.last_frame = self.frames[self.index - 1] if self.index else None
        return self.frames[: self.index]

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
