"""MirrorSource: the twin's ticks on the rig's clock, sample and hold, never waiting."""

from __future__ import annotations

import pytest

from server.riglink.link import RefusedAction
from server.riglink.mirror import MirrorSource
from sim_core.plant import Command
from sim_core.sensors import Measurement


class FakeLink:
    url = "test://rig"
    control = False

    def __init__(self):
        self.listeners = []
        self.last = None

    def send(self, t: float, wob: float) -> None:
        m = Measurement(t, 0.0, 0.0, 0.0, 0.0, 0.0, wob, 0.0, 0.0, 0.0)
        self.last = m
        for fn in self.listeners:
            fn(m)

    def latest(self):
        return self.last

    def add_listener(self, fn, first=None):
        for m in first() if first is not None else ():
            fn(m)
        self.listeners.append(fn)

    def wait_first_sample(self, wait_s):
        raise AssertionError("not reached when a sample came")

    def jam(self):
        raise RefusedAction("jam: not on a connected rig")


def test_ticks_follow_the_rig_clock_with_sample_and_hold():
    link = FakeLink()
    src = MirrorSource(link, dt_s=0.1)
    for k in range(5):  # a 5 Hz rig: samples at 0, 0.2, …, 0.8 s
        link.send(0.2 * k, wob=float(k))
    m = src.reset()
    assert m.t_s == 0.0 and m.wob_n == 0.0
    assert src.ticks_due() == 8  # ticks at 0.1 … 0.8
    got = [src.step(Command()) for _ in range(8)]
    assert [round(g.t_s, 6) for g in got] == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    assert [g.wob_n for g in got] == [0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0]
    assert src.ticks_due() == 0  # the rig has not reached 0.9 s: the session does not step
    link.send(1.05, wob=9.0)
    assert src.ticks_due() == 2
    assert src.truth() is None
    with pytest.raises(RefusedAction):
        src.jam()


def test_a_faster_rig_gives_the_newest_sample_each_tick():
    link = FakeLink()
    src = MirrorSource(link, dt_s=0.1)
    for k in range(11):  # 50 Hz
        link.send(0.02 * k, wob=float(k))
    src.reset()
    assert src.ticks_due() == 2
    assert [src.step(Command()).wob_n for _ in range(2)] == [5.0, 10.0]


def test_a_new_run_starts_from_the_newest_sample_and_the_old_one_stops_hearing():
    link = FakeLink()
    a = MirrorSource(link, dt_s=0.1)
    link.send(0.0, wob=1.0)
    link.send(0.1, wob=2.0)
    b = MirrorSource(link, dt_s=0.1)  # built while a still runs
    m = b.reset()
    assert m.wob_n == 2.0 and m.t_s == 0.1
    a.close()
    link.send(0.2, wob=3.0)
    assert len(link.listeners) == 1 and b.ticks_due() == 1


def test_the_backlog_holds_every_sample_the_run_heard_once():
    link = FakeLink()
    link.send(0.0, 1.0)  # heard before the source existed: the run starts on it
    src = MirrorSource(link, dt_s=0.1, keep_backlog=True)
    src.reset()
    for k in range(1, 6):
        link.send(0.05 * k, 1.0 + k)
    src.step(None)  # takes the samples up to t = 0.1
    backlog = src.backlog()
    assert [m.wob_n for m in backlog] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert src.backlog() == list(src.pending)  # kept for one call only: then only the untaken


def test_without_a_recording_no_backlog_is_kept():
    link = FakeLink()
    link.send(0.0, 1.0)
    src = MirrorSource(link, dt_s=0.1)
    src.reset()
    link.send(0.1, 2.0)
    src.step(None)
    assert src.backlog() == list(src.pending) == []
