"""The twin on a connected rig's clock: a Source that turns a link's samples into twin ticks.

The twin steps at the scenario's dt (0.1 s); a rig sends at its own rate. `MirrorSource` holds
the rig's samples and, for each tick whose time the rig's clock has passed, gives the twin the
newest sample at or before that tick (sample and hold), stamped with the tick's time. So the
twin's EKF, supervisor and guidance run exactly as in simulation whatever the rig's rate, and a
rig that stops sending simply stops the ticks (the link's status says stale, then lost).
`ticks_due()` tells the session how many steps it may take now; `step()` never waits.

Commands go to the link (set-points, only with control enabled); rig-floor actions that need a
simulated rig are refused with the link's reason.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
from collections import deque

from server.alarms import alarm
from server.riglink.link import LinkError, RigLink
from sim_core.plant import Command
from sim_core.sensors import Measurement

MAX_BACKLOG = 20_000  # samples kept for a recording still to begin (the run's build: seconds)


class MirrorSource:
    """A Source for Twin(…, source=MirrorSource(link, dt)); see the module docstring."""

    def __init__(
        self,
        link: RigLink,
        dt_s: float,
        first_sample_wait_s: float = 10.0,
        keep_backlog: bool = False,
    ):
        self.link = link
        self.dt = dt_s
        # a rig's clock is quantised (OPC UA 100 ns, WITS0 1 ms): a sample this close after a
        # tick's time is that tick's
        self.tol = 0.1 * dt_s
        self.wait_s = first_sample_wait_s
        self.pending: deque[Measurement] = deque()
        self.held: Measurement | None = None
        self.tick_t = 0.0  # time of the tick the twin takes next
        self.samples_used = 0
        # with keep_backlog, the samples taken for ticks, kept until the run's recording asks
        # for them (`backlog`): it begins only once the run is built, on samples heard before
        self._taken: list[Measurement] | None = [] if keep_backlog else None
        self.name = f"rig {link.url}"  # the run's source (RunInfo.source)
        # each MirrorSource hears every sample itself (a new run's twin may be built while the
        # current one still runs); the newest sample so far starts it
        self._first = threading.Event()

        def newest() -> list[Measurement]:
            m = link.latest()
            return [] if m is None else [m]

        link.add_listener(self._hear, first=newest)

    @property
    def follows_commands(self) -> bool:
        """The rig acts on the twin's commands only with control enabled (shadow mode)."""
        return bool(self.link.control)

    def _hear(self, m: Measurement) -> None:  # on the link's I/O thread
        self.pending.append(m)
        self._first.set()

    def backlog(self) -> list[Measurement]:
        """The samples this run has heard so far, oldest first (for `RigLink.add_listener(
        first=…)`): those taken for its ticks (built with keep_backlog; kept for one call only)
        and those not yet taken."""
        taken, self._taken = self._taken or [], None
        return taken + list(self.pending)

    def close(self) -> None:
        """Stop hearing the link (the run is over)."""
        with contextlib.suppress(ValueError):
            self.link.listeners.remove(self._hear)

    def _pull(self) -> None:
        """Samples arrive through `_hear`; nothing to fetch."""

    def _latest_t(self) -> float:
        return self.pending[-1].t_s if self.pending else (self.held.t_s if self.held else -1.0)

    def ticks_due(self) -> int:
        """Twin ticks whose time the rig's clock has reached (never waits)."""
        self._pull()
        latest = self._latest_t()
        n = 0
        t = self.tick_t
        while t <= latest + self.tol:
            n += 1
            t += self.dt
        return n

    def _at(self, t: float) -> Measurement:
        while self.pending and self.pending[0].t_s <= t + self.tol:
            self.held = self.pending.popleft()
            self.samples_used += 1
            if self._taken is not None:
                self._taken.append(self.held)
                if len(self._taken) > MAX_BACKLOG:
                    self._taken = None  # no recording began: stop keeping them
        if self.held is None:
            raise LinkError(f"{self.link.url}: no sample from the rig yet")
        return dataclasses.replace(self.held, t_s=t)

    def reset(self, seed: int | None = None) -> Measurement:
        """The first tick: waits (start-up only) for the rig's first sample."""
        if not self._first.wait(self.wait_s):
            self.link.wait_first_sample(0.0)  # raises LinkError with the link's last error
        self.tick_t = self.pending[0].t_s if self.pending else self.held.t_s
        m = self._at(self.tick_t)
        self.tick_t += self.dt
        return m

    def step(self, command: Command) -> Measurement:
        """The next tick's sample; the command goes to the rig only with control enabled."""
        if self.link.control:
            self.link.command(command)
        self._pull()
        m = self._at(self.tick_t)
        self.tick_t += self.dt
        return m

    def truth(self) -> None:
        return None

    def jam(self) -> None:
        self.link.jam()  # refused, with the reason

    def set_params(self, params) -> None:
        """The rig's BHA is what it is; the twin keeps its own model parameters."""


def mirror_alarms(status) -> list[dict]:
    """Rig-floor alarms from a link's status (LinkStatus): stale, lost, rejected and dropped."""
    out = []
    age = status.age_s
    if status.lost:
        out.append(
            alarm(
                "alarm", "rig_link_lost", f"rig link lost: no sample for {age:.0f} s ({status.url})"
            )
        )
    elif status.stale:
        what = "no sample yet" if age is None else f"no sample for {age:.1f} s"
        out.append(alarm("alarm", "rig_link_stale", f"rig link stale: {what} ({status.url})"))
    if status.rejected or status.dropped:
        reasons = ", ".join(
            f"{k} {v}"
            for k, v in sorted(status.counts.items())
            if k.split(":")[0]
            in ("nan", "out_of_range", "missing", "unparsable", "duplicate", "time_backwards")
        )
        out.append(
            alarm(
                "warning",
                "rig_samples_bad",
                f"rig samples rejected {status.rejected}, dropped {status.dropped} ({reasons})",
            )
        )
    if status.stuck:
        out.append(
            alarm("warning", "rig_signal_stuck", f"rig signal stuck: {', '.join(status.stuck)}")
        )
    return out
