"""The sample gate: rejected and dropped samples by reason, dropouts, stuck values, rate, ages."""

from __future__ import annotations

import math

from server.riglink.status import SampleGate


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _gate(clock) -> SampleGate:
    return SampleGate(
        {"WOB": (-1e6, 1e6)}, ("WOB",), stuck_signals=("Inc",), stuck_samples=5, clock=clock
    )


def test_bad_samples_are_rejected_and_counted():
    c = Clock()
    g = _gate(c)
    assert g.check(1.0, {"WOB": 1.0, "Inc": 0.1}) is None
    assert g.check(2.0, {"WOB": math.nan}) == "nan:WOB"
    assert g.check(3.0, {"WOB": -9.999e6}) == "out_of_range:WOB"
    assert g.check(4.0, {"Inc": 0.1}) == "missing:WOB"
    assert g.check(math.nan, {"WOB": 1.0}) == "nan:time"
    g.unparsable()
    s = g.status(url="u", protocol="p", connected=True, control=False, reconnects=0)
    assert (s.received, s.accepted, s.rejected, s.dropped) == (6, 1, 5, 0)
    assert s.counts == {
        "nan:WOB": 1,
        "out_of_range:WOB": 1,
        "missing:WOB": 1,
        "nan:time": 1,
        "unparsable": 1,
    }


def test_time_must_move_forward():
    g = _gate(Clock())
    assert g.check(5.0, {"WOB": 1.0}) is None
    assert g.check(5.0, {"WOB": 2.0}) == "duplicate"
    assert g.check(4.9, {"WOB": 2.0}) == "time_backwards"
    assert g.check(5.1, {"WOB": 2.0}) is None
    assert g.counts["duplicate"] == 1 and g.counts["time_backwards"] == 1 and g.dropped == 2


def test_stale_lost_and_dropouts_on_the_receivers_clock():
    c = Clock()
    g = _gate(c)
    s = g.status(url="u", protocol="p", connected=False, control=False, reconnects=0)
    assert s.stale and not s.lost and s.age_s is None
    g.check(1.0, {"WOB": 1.0})
    c.t += 1.9
    assert not g.status(url="u", protocol="p", connected=True, control=False, reconnects=0).stale
    c.t += 0.2
    s = g.status(url="u", protocol="p", connected=True, control=False, reconnects=0)
    assert s.stale and not s.lost
    c.t += 28.0
    assert g.status(url="u", protocol="p", connected=True, control=False, reconnects=0).lost
    g.check(2.0, {"WOB": 1.0})
    assert g.counts["dropout"] == 1


def test_rate_over_the_window():
    c = Clock()
    g = _gate(c)
    for k in range(60):
        g.check(float(k), {"WOB": 1.0, "Inc": float(k)})
        c.t += 0.1
    s = g.status(url="u", protocol="p", connected=True, control=False, reconnects=0)
    assert abs(s.rate_hz - 10.0) < 0.3


def test_stuck_only_after_a_signal_that_varied_freezes():
    g = _gate(Clock())
    for k in range(8):  # a constant signal from the start is not stuck (e.g. a vertical hole)
        g.check(float(k), {"WOB": 1.0, "Inc": 0.0})
    assert g.stuck_now() == []
    for k in range(8, 16):
        g.check(float(k), {"WOB": 1.0, "Inc": 0.01 * k})
    for k in range(16, 20):
        g.check(float(k), {"WOB": 1.0, "Inc": 9.0})
    assert g.stuck_now() == []  # 4 identical readings < 5
    g.check(20.0, {"WOB": 1.0, "Inc": 9.0})
    assert g.stuck_now() == ["Inc"] and g.counts["stuck:Inc"] == 1
    g.check(21.0, {"WOB": 1.0, "Inc": 9.5})
    assert g.stuck_now() == []
