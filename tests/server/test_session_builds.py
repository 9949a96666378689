"""New runs are built off the session thread (server.builds through Session.rebuild): the run
under way keeps stepping and the feed keeps publishing meanwhile, a newer request supersedes an
older one, the loop rolls to its next seed without blocking, and a failed build is answered
with its reason while the service stays up."""

from __future__ import annotations

import json
import threading
import time

import pytest

from server.session import Session
from sim_core.twin import Twin
from tests.server.conftest import s3_noisy, wait_for


class SlowBuilder:
    """A builder that holds each build until released (or cancelled), counting calls."""

    def __init__(self):
        self.release = threading.Event()
        self.entered: list[int | None] = []
        self.ended: list[str] = []
        self.threads: list[threading.Thread] = []
        self.fail: Exception | None = None
        self.heeds_cancel = threading.Event()  # cleared: a build under way ignores cancelling
        self.heeds_cancel.set()

    def __call__(self, sc, seed, cancelled):
        self.entered.append(seed)
        self.threads.append(threading.current_thread())
        while not self.release.wait(0.01):
            if self.heeds_cancel.is_set() and cancelled():
                self.ended.append("cancelled")
                from server.builds import BuildCancelled

                raise BuildCancelled
        if self.fail is not None:
            self.ended.append("failed")
            raise self.fail
        self.ended.append("built")
        return Twin(sc, seed=seed)


def _live(s: Session) -> dict:
    return json.loads(s.latest_pair[1])


@pytest.fixture
def slow():
    return SlowBuilder()


def _session(slow, **kw) -> Session:
    s = Session(s3_noisy(), speed=50.0, builder=slow, **kw)
    s.start()
    return s


def test_the_session_keeps_stepping_and_publishing_during_a_build(slow):
    s = _session(slow)
    try:
        wait_for(lambda: s.twin.tick > 5, what="ticks")
        fut = s.rebuild(scenario=s.sc, what="reset", seed=7)
        wait_for(lambda: slow.entered, what="the build to start")
        assert slow.threads[0] is not s._thread  # built off the session thread
        wait_for(lambda: _live(s)["status"]["building"] == "reset", what="status building")
        assert any(a["code"] == "building" for a in _live(s)["alarms"])
        seq0, tick0 = s.seq, s.twin.tick
        time.sleep(1.0)
        assert not fut.done()
        assert s.seq > seq0 + 5, "the feed stopped publishing during the build"
        assert s.twin.tick > tick0, "the run stopped stepping during the build"
        assert s.run_id == 0
        slow.release.set()
        res = fut.result(30)
        assert res.ok and s.run_id == 1 and s.record.info.seed == 7
        wait_for(lambda: _live(s)["status"]["building"] is None, what="building cleared")
        wait_for(lambda: not s._builds.worker_alive, what="the build thread to end")
    finally:
        slow.release.set()
        assert s.stop()


def test_a_newer_request_supersedes_a_build_under_way(slow):
    s = _session(slow)
    try:
        first = s.rebuild(scenario=s.sc, what="targets", seed=11)
        wait_for(lambda: slow.entered == [11], what="the first build to start")
        second = s.rebuild(scenario=s.sc, what="scenario", seed=12)
        res1 = first.result(10)
        assert res1.code == 409 and "superseded" in res1.message
        wait_for(lambda: slow.ended[:1] == ["cancelled"], what="the first build to stop")
        wait_for(lambda: slow.entered == [11, 12], what="the second build to start")
        assert _live(s)["status"]["building"] == "scenario" or s.building == "scenario"
        slow.release.set()
        res2 = second.result(30)
        assert res2.ok, res2.message
        assert s.run_id == 1 and s.record.info.seed == 12  # the newest request won
        wait_for(lambda: not s._builds.worker_alive, what="the build thread to end")
    finally:
        slow.release.set()
        assert s.stop()


def test_a_waiting_request_is_superseded_at_once(slow):
    s = _session(slow)
    try:
        # build a does not stop before b and c have come (else b could start meanwhile)
        slow.heeds_cancel.clear()
        a = s.rebuild(scenario=s.sc, what="a", seed=1)
        wait_for(lambda: slow.entered == [1], what="build a to start")
        b = s.rebuild(scenario=s.sc, what="b", seed=2)
        c = s.rebuild(scenario=s.sc, what="c", seed=3)
        assert b.result(5).code == 409  # never built: replaced while waiting, a still under way
        assert slow.entered == [1]
        slow.heeds_cancel.set()
        assert a.result(10).code == 409
        slow.release.set()
        assert c.result(30).ok and s.record.info.seed == 3
        assert 2 not in slow.entered
    finally:
        slow.release.set()
        assert s.stop()


def test_loop_rolls_to_the_next_seed_without_blocking(slow):
    short = s3_noisy().model_copy(update={"max_sim_time_s": 3.0})
    s = Session(short, speed=50.0, loop=True, loop_hold_s=0.0, builder=slow)
    s.start()
    try:
        seed0 = s.record.info.seed
        wait_for(lambda: slow.entered, timeout=30, what="the loop's next build")
        assert slow.entered == [seed0 + 1]
        assert s.state == "finished"
        wait_for(lambda: (_live(s)["status"]["building"] or "").startswith("loop"), what="status")
        seq0 = s.seq
        time.sleep(1.5)  # the session thread publishes at least once a second while it waits
        assert s.seq > seq0, "the session thread blocked on the loop's build"
        assert s.submit("summary").result(2).ok  # and still answers actions
        assert len(slow.entered) == 1  # asked once, not every iteration
        slow.release.set()
        wait_for(lambda: s.run_id == 1 and s.state in ("running", "finished"), what="next run")
        assert s.record.info.seed == seed0 + 1
    finally:
        slow.release.set()
        assert s.stop()


def test_start_after_a_finished_run_builds_off_the_session_thread(slow):
    short = s3_noisy().model_copy(update={"max_sim_time_s": 2.0})
    s = Session(short, speed=50.0, builder=slow)
    s.start()
    try:
        wait_for(lambda: s.state == "finished", timeout=30, what="the run to finish")
        fut = s.submit("start")
        wait_for(lambda: slow.entered, what="the start's build")
        assert slow.threads[0] is not s._thread
        seq0 = s.seq
        time.sleep(1.5)
        assert not fut.done() and s.seq > seq0
        assert s.submit("summary").result(2).ok
        slow.release.set()
        res = fut.result(30)
        assert res.ok and s.run_id == 1
    finally:
        slow.release.set()
        assert s.stop()


def test_an_exception_in_a_build_is_answered_and_the_service_stays_up(slow):
    s = _session(slow)
    try:
        slow.fail = RuntimeError("the builder broke")
        slow.release.set()
        res = s.rebuild(scenario=s.sc, what="targets").result(30)
        assert res.code == 500 and "the builder broke" in res.message
        assert s.alive and s.state == "running" and s.run_id == 0
        live = wait_for(lambda: _live(s)["status"]["build_error"] and _live(s), what="shown")
        assert "the builder broke" in live["status"]["build_error"]
        assert any(a["code"] == "build_failed" for a in live["alarms"])
        tick = s.twin.tick
        wait_for(lambda: s.twin.tick > tick, what="the run to go on stepping")
        slow.fail = None
        assert s.rebuild(scenario=s.sc, what="reset").result(30).ok
        assert s.run_id == 1
        wait_for(lambda: _live(s)["status"]["build_error"] is None, what="the error cleared")
    finally:
        slow.release.set()
        assert s.stop()


def test_an_invalid_scenario_is_a_422_with_the_field():
    s = Session(s3_noisy(), speed=50.0)
    s.start()
    try:
        res = s.rebuild({"targets": [[0.0, 0.0, 0.5], [0.0, 0.0, 0.3]]}, what="targets").result(30)
        assert res.code == 422 and "targets" in res.message
        assert s.alive and s.run_id == 0
    finally:
        assert s.stop()


def test_a_real_build_of_many_targets_does_not_stall_the_feed():
    """The largest target list the limits allow, with the NMPC path: built off the thread."""
    from sim_core.config import MAX_TARGETS

    s = Session(s3_noisy(), speed=50.0)
    s.start()
    try:
        wait_for(lambda: s.twin.tick > 5, what="ticks")
        z = [0.2 + 0.4 * k / (MAX_TARGETS - 1) for k in range(MAX_TARGETS)]
        targets = [[0.002 * k, 0.0, zk] for k, zk in enumerate(z)]
        gaps: list[float] = []
        fut = s.rebuild({"targets": targets, "path": {"method": "nmpc"}}, what="targets")
        last_seq, last_t = s.seq, time.monotonic()
        while not fut.done():
            if s.seq != last_seq:
                gaps.append(time.monotonic() - last_t)
                last_seq, last_t = s.seq, time.monotonic()
            time.sleep(0.01)
        res = fut.result()
        assert res.ok, res.message
        assert len(s.record.info.targets_i) == MAX_TARGETS
        assert max(gaps, default=0.0) < 1.5, f"the feed paused {max(gaps):.2f} s during a build"
    finally:
        assert s.stop()


def test_a_superseded_twin_build_stops_at_its_next_checkpoint(monkeypatch):
    """The default builder passes the cancel through Twin's checkpoints: a build superseded
    while its reference path is planned goes no further (no controllers built for it)."""
    import sim_core.twin as twin_mod

    real_ref, real_dir = twin_mod.build_reference, twin_mod.make_directional
    planned, go = threading.Event(), threading.Event()
    directional_for: list[int] = []

    def ref(sc, params):
        out = real_ref(sc, params)
        if len(sc.targets) == 4:  # the build to be superseded: hold it after its path
            planned.set()
            go.wait(10)
        return out

    def directional(sc, store, simple):
        directional_for.append(len(sc.targets))
        return real_dir(sc, store, simple)

    monkeypatch.setattr(twin_mod, "build_reference", ref)
    monkeypatch.setattr(twin_mod, "make_directional", directional)
    s = Session(s3_noisy(), speed=50.0)
    s.start()
    try:
        four = [[0.0, 0.0, 0.2], [0.03, 0.0, 0.4], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]]
        first = s.rebuild({"targets": four}, what="targets")
        assert planned.wait(30), "the first build did not start"
        second = s.rebuild(scenario=s.sc, what="reset")
        go.set()
        assert first.result(30).code == 409
        assert second.result(30).ok and len(s.record.info.targets_i) == 3
        assert 4 not in directional_for  # abandoned at the checkpoint after its path
    finally:
        go.set()
        assert s.stop()
