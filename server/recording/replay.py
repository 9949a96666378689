"""A recording played back: as a stream of its Frames (real time × speed, pause, seek) or as a
Source of the Measurements it holds (so a twin can run again on a rig's recorded data)."""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable
from typing import Any

from server.recording.store import Recording
from server.riglink.link import RefusedAction
from sim_core.plant import Command
from sim_core.sensors import Measurement
from sim_core.telemetry import MEASURED_FIELDS


class FrameReplay:
    """The recorded Frames in order, released at real time × `speed` of their own clock."""

    def __init__(
        self, recording: Recording, speed: float = 1.0, clock: Callable[[], float] = time.monotonic
    ):
        self.frames: list[Any] = list(recording.frames())
        self.times = [f.t_s for f in self.frames]
        self.clock = clock
        self.speed = speed
        self.cursor = 0
        self.paused = False
        self._anchor_wall = clock()
        self._anchor_t = self.times[0] if self.times else 0.0

    @property
    def t_s(self) -> float:
        """The replay's position on the recording's clock."""
        if self.paused:
            return self._anchor_t
        return self._anchor_t + (self.clock() - self._anchor_wall) * self.speed

    @property
    def done(self) -> bool:
        return self.cursor >= len(self.frames)

    def due(self) -> list[Any]:
        """The Frames whose time has come since the last call."""
        t = self.t_s
        end = bisect.bisect_right(self.times, t + 1e-9, lo=self.cursor)
        out = self.frames[self.cursor : end]
        self.cursor = end
        return out

    def _rebase(self) -> None:
        self._anchor_t, self._anchor_wall = self.t_s, self.clock()

    def pause(self) -> None:
        self._rebase()
        self.paused = True

    def resume(self) -> None:
        self._anchor_wall = self.clock()
        self.paused = False

    def set_speed(self, speed: float) -> None:
        if not speed > 0:
            raise ValueError("speed: must be positive")
        self._rebase()
        self.speed = speed

    def seek(self, t_s: float) -> None:
        """Go to recording time `t_s`: the next `due()` starts with the first Frame at or after it."""
        self.cursor = bisect.bisect_left(self.times, t_s)
        self._anchor_t, self._anchor_wall = t_s, self.clock()


class ReplaySource:
    """A Source of the recorded samples (a rig's), or of the Frames' sensor readings.

    `use`: "samples" (the rig's samples as received; the Frames' readings when there are none)
    or "frames" (each tick's reading as the twin saw it: a mirrored run replays tick for tick).
    """

    def __init__(self, recording: Recording, use: str = "samples"):
        if use not in ("samples", "frames"):
            raise ValueError(f"use: '{use}' is not 'samples' or 'frames'")
        samples = [m for _, m in recording.samples()] if use == "samples" else []
        if not samples:
            samples = [
                Measurement(t_s=f.t_s, **{k: getattr(f, k) for k in MEASURED_FIELDS})
                for f in recording.frames()
            ]
        if not samples:
            raise ValueError(f"{recording.path}: the recording holds no samples")
        self.samples = samples
        self.k = 0

    def reset(self, seed: int | None = None) -> Measurement:
        self.k = 0
        return self.samples[0]

    def step(self, command: Command) -> Measurement:
        """The next recorded sample (the last one again at the end); the command is not sent."""
        self.k = min(self.k + 1, len(self.samples) - 1)
        return self.samples[self.k]

    @property
    def done(self) -> bool:
        return self.k >= len(self.samples) - 1

    def truth(self) -> None:
        return None

    def jam(self) -> None:
        raise RefusedAction("jam drilling is a simulation action; a replay cannot be jammed")

    def set_params(self, params) -> None:
        """A recording does not change with the model's parameters."""
