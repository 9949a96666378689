"""What a link knows about the samples it receives: the gate every sample passes and the status.

The gate (one per link) rejects bad samples — a required signal missing, a value not finite or
out of its plausible range, a message that does not parse — and drops samples whose time does not
move forward (duplicates, time going backwards). It flags stuck values (a signal that varied
sample to sample reading the same for `stuck_samples` in a row) and dropouts (a gap longer than
the stale time). Everything is counted by reason. Ages are on the receiver's monotonic clock.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

REJECTED = "rejected"
DROPPED = "dropped"
RATE_WINDOW_S = 5.0


@dataclass
class LinkStatus:
    """A link's health as the display shows it (ages in s of wall time, rate in samples/s)."""

    url: str
    protocol: str
    connected: bool
    control: bool
    age_s: float | None  # since the last accepted sample; None before the first
    rate_hz: float
    received: int
    accepted: int
    rejected: int
    dropped: int
    stale: bool  # no sample for stale_s: alarm
    lost: bool  # no sample for lost_s: link lost (the EDR convention)
    stuck: list[str]  # signals reading the same value now
    reconnects: int
    counts: dict[str, int] = field(default_factory=dict)  # by reason
    last_error: str | None = None
    mapped: dict[str, str] = field(default_factory=dict)  # twin signal → rig node / item

    def as_dict(self) -> dict:
        return asdict(self)


class SampleGate:
    """Checks, orders and counts samples; thread-safe (the I/O thread writes, anyone reads)."""

    def __init__(
        self,
        ranges: dict[str, tuple[float, float]],
        required: tuple[str, ...],
        stuck_signals: tuple[str, ...] = (),
        stuck_samples: int = 10,
        stale_s: float = 2.0,
        lost_s: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.ranges = ranges
        self.required = required
        self.stuck_signals = stuck_signals
        self.stuck_samples = stuck_samples
        self.stale_s = stale_s
        self.lost_s = lost_s
        self.clock = clock
        self.lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self.received = self.accepted = self.rejected = self.dropped = 0
        self.last_t: float | None = None
        self.last_rx: float | None = None
        self.rx_times: deque[float] = deque()
        self._runs: dict[str, list] = {s: [None, 0, 0, False] for s in stuck_signals}
        # per signal: [last value, repeats in a row, changes in a row before the repeats, flagged]

    # ------------------------------------------------------------------ verdicts
    def unparsable(self, what: str = "unparsable") -> None:
        """A message that is not a sample at all (garbage, a bad number, a bad record)."""
        with self.lock:
            self.received += 1
            self.rejected += 1
            self.counts[what] += 1

    def note(self, what: str) -> None:
        """Count an event that is not a sample (disconnect, unknown item, overflow)."""
        with self.lock:
            self.counts[what] += 1

    def check(self, t_rig: float, values: dict[str, float]) -> str | None:
        """None if the sample is accepted, else why not ('nan:WOB', 'duplicate', …)."""
        with self.lock:
            self.received += 1
            reason = self._content(t_rig, values)
            if reason is not None:
                self.rejected += 1
                self.counts[reason] += 1
                return reason
            if self.last_t is not None and t_rig <= self.last_t:
                reason = "duplicate" if t_rig == self.last_t else "time_backwards"
                self.dropped += 1
                self.counts[reason] += 1
                return reason
            now = self.clock()
            if self.last_rx is not None and now - self.last_rx > self.stale_s:
                self.counts["dropout"] += 1
            self.last_t, self.last_rx = t_rig, now
            self.accepted += 1
            self.rx_times.append(now)
            while self.rx_times and self.rx_times[0] < now - RATE_WINDOW_S:
                self.rx_times.popleft()
            self._stuck(values)
            return None

    def _content(self, t_rig: float, values: dict[str, float]) -> str | None:
        if not math.isfinite(t_rig):
            return "nan:time"
        for name in self.required:
            if name not in values:
                return f"missing:{name}"
        # the required signals first, so a bad WOB is named rather than what follows from it
        ordered = [*(n for n in self.required if n in values), *values]
        for name in ordered:
            v = values[name]
            if v is None or not math.isfinite(v):
                return f"nan:{name}"
            lo, hi = self.ranges.get(name, (-math.inf, math.inf))
            if not lo <= v <= hi:
                return f"out_of_range:{name}"
        return None

    def _stuck(self, values: dict[str, float]) -> None:
        for name, run in self._runs.items():
            v = values.get(name)
            if v is None:
                continue
            if v == run[0]:
                run[1] += 1
                if run[1] + 1 >= self.stuck_samples and run[2] >= self.stuck_samples and not run[3]:
                    run[3] = True
                    self.counts[f"stuck:{name}"] += 1
            else:
                run[2] = run[2] + 1 if run[1] == 0 else 1
                run[0], run[1], run[3] = v, 0, False

    # ------------------------------------------------------------------ read-outs
    def stuck_now(self) -> list[str]:
        with self.lock:
            return [n for n, run in self._runs.items() if run[3]]

    def age_s(self) -> float | None:
        with self.lock:
            return None if self.last_rx is None else self.clock() - self.last_rx

    def status(self, **link) -> LinkStatus:
        """The status now; `link` gives url, protocol, connected, control, reconnects, …"""
        age = self.age_s()
        with self.lock:
            now = self.clock()
            n = sum(1 for t in self.rx_times if t >= now - RATE_WINDOW_S)
            span = min(RATE_WINDOW_S, now - self.rx_times[0]) if self.rx_times else 0.0
            rate = (n - 1) / span if n > 1 and span > 0 else 0.0
            counts = dict(self.counts)
            received, accepted = self.received, self.accepted
            rejected, dropped = self.rejected, self.dropped
        return LinkStatus(
            age_s=age,
            rate_hz=rate,
            received=received,
            accepted=accepted,
            rejected=rejected,
            dropped=dropped,
            stale=age is None or age > self.stale_s,
            lost=age is not None and age > self.lost_s,
            stuck=self.stuck_now(),
            counts=counts,
            **link,
        )
