"""The Session without HTTP: clean shutdown, the wire schema in sync with the Frame, drop-oldest
feed queues, and graceful degradation when the machine cannot keep the requested speed."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import time

import numpy as np

from server import schema
from server.session import Session, Subscriber
from sim_core.telemetry import Frame
from sim_core.twin import Twin
from tests.server.conftest import s3_noisy, wait_for


def test_thread_stops_cleanly_and_refuses_actions_after():
    s = Session(s3_noisy(), speed=50.0)
    s.start()
    wait_for(lambda: s.twin.tick > 10, what="ticks")
    t0 = time.monotonic()
    assert s.stop(timeout=5.0)
    assert time.monotonic() - t0 < 2.0 and not s.alive
    res = s.submit("pause").result(1.0)
    assert res.code == 503


def test_every_frame_field_is_on_the_wire():
    names = {f.name for f in dataclasses.fields(Frame)}
    assert names == set(schema.FrameWire.model_fields)
    props = schema.json_schemas()["frame"]["properties"]
    assert names == set(props)
    assert all(props[n].get("description") for n in names)  # every field says what it is


def test_non_finite_values_become_null_and_validate():
    twin = Twin(s3_noisy())
    for _ in range(30):
        f = twin.step()
    g = dataclasses.replace(f.guidance[0], dls_required_rad_m=math.inf, tool_face_rad=math.nan)
    f = dataclasses.replace(f, guidance=[g], phi_ref=math.nan, est_pos_i=np.array([np.nan, 0, 1]))
    wire = schema.frame_to_wire(f)
    text = json.dumps(wire, allow_nan=False)
    back = schema.FrameWire.model_validate_json(text)
    assert back.guidance[0].dls_required_rad_m is None and back.phi_ref is None
    assert back.est_pos_i == [None, 0.0, 1.0]


def test_subscriber_queue_drops_oldest():
    async def go():
        sub = Subscriber(maxsize=3)
        for k in range(5):
            sub.put((k, str(k)))
        return sub.dropped, [sub.queue.get_nowait()[0] for _ in range(3)]

    dropped, left = asyncio.run(go())
    assert dropped == 2 and left == [2, 3, 4]


def test_a_stalled_display_does_not_slow_the_twin():
    async def go():
        s = Session(s3_noisy(), speed=20.0, feed_hz=20.0)
        s.hub.bind(asyncio.get_running_loop())
        s.hub.maxsize = 4
        sub = s.hub.subscribe()  # never read
        s.start()
        await asyncio.sleep(2.0)
        s.stop()
        return s, sub

    s, sub = asyncio.run(go())
    assert s.twin.t > 0.8 * 20.0 * 2.0 - 2.0  # kept (nearly) real time × 20
    assert sub.dropped > 0 and sub.queue.qsize() == sub.queue.maxsize


def test_too_fast_degrades_and_reports_the_achieved_speed():
    s = Session(s3_noisy(), speed=200.0, step_budget=0.02)  # ≈ 1 ms of stepping per 50 ms
    s.start()
    try:
        wait_for(lambda: s.twin.t > 2.0 and s.behind, timeout=10, what="behind")
        st = s.latest
        wait_for(lambda: any(a["code"] == "behind" for a in s.latest["alarms"]), what="alarm")
        assert st["status"]["achieved_speed"] < 150
        assert s.call("speed", speed=10.0).ok
        wait_for(lambda: not s.behind and s.achieved_speed > 5, timeout=10, what="keeping up")
    finally:
        s.stop()


def test_scene_updates_at_least_ten_times_a_second_without_errors():
    import viser

    from server.scene import Scene

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = Session(s3_noisy(), speed=1.0)
    scene = Scene(srv, s)
    calls = []
    real = scene.update
    scene.update = lambda *a: (calls.append(time.perf_counter()), real(*a))
    s.attach_scene(scene)
    s.start()
    try:
        time.sleep(2.0)
    finally:
        s.stop()
        srv.stop()
    rate = (len(calls) - 1) / (calls[-1] - calls[0])
    assert rate >= 9.5, rate  # real time × 1: one tick per 0.1 s, each one shown
    assert s.scene_errors == 0
    assert scene.est_path.n_points >= 1


# ----------------------------------------------------------------------------- a run that fails
def _fails_then_recovers(s: Session, break_it, mend_it, what: str) -> None:
    """`break_it()` makes the next iterations raise; the run must end in 'error' with the reason
    shown and the thread alive; after `mend_it()` a start begins a new run that steps."""
    s.start()
    try:
        wait_for(lambda: s.record.last is not None, what="the first Frame")
        break_it()
        wait_for(lambda: s.state == "error", timeout=20, what=f"the run to end ({what})")
        assert s.alive and s.health()["thread_alive"] and s.health()["status"] == "ok"
        assert s.error and what in s.error
        live = wait_for(
            lambda: (lv := json.loads(s.latest_pair[1]))["status"]["state"] == "error" and lv,
            what="the failed run's state on the feed",
        )
        assert what in live["status"]["error"]
        assert any(a["code"] == "error" for a in live["alarms"])
        schema.LiveState.model_validate(live)
        mend_it()
        res = s.submit("start").result(30)
        assert res.ok, res.message
        run = s.run_id
        wait_for(
            lambda: s.state == "running" and s.run_id == run and len(s.record.frames) > 5,
            timeout=30,
            what="the new run to step",
        )
    finally:
        assert s.stop()


def test_an_exception_while_stepping_ends_the_run_only():
    s = Session(s3_noisy(), speed=50.0)
    real = Twin.step

    def broken(self):
        raise RuntimeError("stepping broke")

    _fails_then_recovers(
        s,
        lambda: setattr(Twin, "step", broken),
        lambda: setattr(Twin, "step", real),
        "stepping broke",
    )


def test_an_exception_while_publishing_ends_the_run_only(monkeypatch):
    from server import alarms

    s = Session(s3_noisy(), speed=50.0)
    real = alarms.alarms

    def broken(*a, **k):
        raise ValueError("publishing broke")

    _fails_then_recovers(
        s,
        lambda: monkeypatch.setattr(alarms, "alarms", broken),
        lambda: monkeypatch.setattr(alarms, "alarms", real),
        "publishing broke",
    )


def test_an_exception_while_recording_ends_the_run_only(monkeypatch):
    s = Session(s3_noisy(), speed=50.0)
    cls = type(s.record)
    real = cls.add

    def broken(self, frame):
        raise KeyError("recording broke")

    _fails_then_recovers(
        s,
        lambda: monkeypatch.setattr(cls, "add", broken),
        lambda: monkeypatch.setattr(cls, "add", real),
        "recording broke",
    )


def test_a_non_finite_number_in_the_state_is_published_as_null(monkeypatch):
    """The issue's reproducer went through json.dumps raising on an infinite DLS."""
    s = Session(s3_noisy(), speed=50.0, autostart=False)
    real = s._status_now
    monkeypatch.setattr(s, "_status_now", lambda: {**real(), "bha_dls_deg_m": math.inf})
    s._publish()
    live = json.loads(s.latest_pair[1])
    assert live["status"]["bha_dls_deg_m"] is None


def test_a_recording_that_falls_behind_holds_the_run_back(tmp_path):
    """The session steps no tick ahead of a writer more than BEHIND_S behind: the run goes
    slower and says so; nothing is dropped; it goes on when the writer catches up."""
    from server.recording.store import Recording
    from tests.server.recording.test_store import _stalled

    s = Session(s3_noisy(), speed=50.0, record_dir=tmp_path)
    rec = s.recorder
    inside, release = _stalled(rec)
    s.start()
    try:
        assert inside.wait(20)
        st = wait_for(
            lambda: (
                (x := s.latest["status"]["recorder"])
                and x["lag_s"] > 0.6
                and any(a["code"] == "recording_behind" for a in s.latest["alarms"])
                and x
            ),
            what="the recording_behind alarm",
        )
        held = s.twin.tick
        wait_for(lambda: rec.lag_s() > 1.5, what="more lag")
        assert s.twin.tick == held  # not one tick more while the writer is stuck
        release.set()
        wait_for(lambda: s.twin.tick > held + 50, what="the run going on")
        assert st["dropped"] == 0
    finally:
        release.set()
        assert s.stop()
    with Recording(rec.path) as r:
        t = np.array([f.t_s for f in r.frames()])
    assert rec.status().dropped == 0 and len(t) == s.twin.tick
    assert np.allclose(np.diff(t), s.twin.info.dt_s)
