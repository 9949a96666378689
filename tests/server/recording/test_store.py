"""Recording to SQLite: exact round trip of Frames and samples, replay, a writer that falls\nbehind, and kill -9 of a real server at ×50."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import httpx
import numpy as np
import pytest

from server.recording.codec import dumps, loads
from server.recording.replay import FrameReplay, ReplaySource
from server.recording.store import (
    BEHIND_S,
    SCHEMA_VERSION,
    Recorder,
    Recording,
    RecordingError,
    recording_alarms,
)
from server.riglink.testing import free_port
from server.testing import follow_feed
from sim_core.plant import Command
from sim_core.twin import Twin
from tests.conftest import ROOT, _load
from tests.server.conftest import wait_for


def same(a, b) -> bool:
    """Equal value for value and type for type, NaN equal to NaN."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, np.generic):
        return same(a.item(), b.item())
    if dataclasses.is_dataclass(a):
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


@pytest.fixture(scope="module")
def frames():
    twin = Twin(_load("s3-competition-surveys"), seed=3)
    out = []
    while len(out) < 3000:  # tag rock, the pilot hole, a survey or two
        out.append(twin.step())
    return out, twin


def test_codec_gives_back_every_frame_exactly(frames):
    fs, twin = frames
    for f in fs[::50] + fs[-5:]:
        assert same(loads(dumps(f)), f)
    m = twin.meas
    assert same(loads(dumps(m)), m)


def test_codec_gives_back_the_run_information(frames):
    _, twin = frames
    assert same(loads(dumps(twin.info)), twin.info)
    assert loads(dumps(twin.info)).scenario == twin.info.scenario


def test_codec_builds_only_project_classes():
    with pytest.raises(ValueError, match="outside this project"):
        loads('{"__dc__": "subprocess:Popen", "args": ["true"]}')


def test_recorder_then_replay_gives_back_the_frames(tmp_path, frames):
    fs, twin = frames
    path = tmp_path / "run.sqlite"
    with Recorder(path, {"scenario": "s3-competition-surveys", "seed": 3}) as rec:
        for f in fs:
            rec.frame(f)
        rec.sample(twin.meas, "sim")
    assert rec.written == {"frames": len(fs), "samples": 1}
    with Recording(path) as r:
        assert r.schema_version == SCHEMA_VERSION and r.run["seed"] == 3 and r.integrity_ok()
        assert r.count() == len(fs)
        back = list(r.frames())
        assert len(back) == len(fs) and all(same(a, b) for a, b in zip(back, fs, strict=True))
        clock = [0.0]
        rp = FrameReplay(r, speed=10.0, clock=lambda: clock[0])
        assert len(rp.due()) == 1  # the first Frame at once
        clock[0] = 1.0  # 1 s of wall at ×10 → 10 s of run time
        got = rp.due()
        assert got[-1].t_s <= fs[0].t_s + 10.0 + 1e-9 < fs[len(got) + 1].t_s
        rp.pause()
        clock[0] = 5.0
        assert rp.due() == []
        rp.seek(100.0)
        rp.resume()
        clock[0] = 5.1  # 1 s of run time after the seek
        got = rp.due()
        assert 100.0 <= got[0].t_s < 100.1 and got[-1].t_s <= 101.0 + 1e-9
        src = ReplaySource(r)
        assert same(src.reset(), twin.meas) and src.truth() is None
        assert same(src.step(Command()), twin.meas)  # one sample: the last one again


def _stalled(rec: Recorder) -> tuple[threading.Event, threading.Event]:
    """Make the writer stop inside its next encoding until `release` is set."""
    inside, release = threading.Event(), threading.Event()
    real = rec._encoder.encode

    def slow(obj):
        inside.set()
        release.wait(30)
        return real(obj)

    rec._encoder.encode = slow
    return inside, release


def test_a_writer_that_falls_behind_says_so_and_counts_what_it_drops(tmp_path, frames):
    fs, _ = frames
    path = tmp_path / "slow.sqlite"
    rec = Recorder(path, max_queued=4)
    inside, release = _stalled(rec)
    rec.frame(fs[0])
    assert inside.wait(10)  # the writer holds Frame 0
    t0 = time.monotonic()
    for f in fs[1:11]:  # 4 fit in the queue, 6 do not: counted, and the caller never waits
        rec.frame(f)
    assert time.monotonic() - t0 < 0.5
    st = rec.status()
    assert st.dropped == 6 and st.backlog == 5
    deadline = time.monotonic() + 10
    while not rec.behind() and time.monotonic() < deadline:
        time.sleep(0.02)
    st = rec.status()
    assert st.behind and st.lag_s > BEHIND_S
    codes = {a["code"] for a in recording_alarms(st)}
    assert codes == {"recording_dropped", "recording_behind"}
    release.set()
    rec.close()
    st = rec.status()
    assert st.backlog == 0 and st.lag_s == 0.0 and not st.behind and st.frames == 5
    with Recording(path) as r:
        assert [f.t_s for f in r.frames()] == [f.t_s for f in fs[:5]]


def test_a_writer_that_fails_is_an_alarm(tmp_path, frames):
    fs, _ = frames
    rec = Recorder(tmp_path / "fails.sqlite")

    def broken(obj):
        raise OSError("disk full")

    rec._encoder.encode = broken
    rec.frame(fs[0])
    rec._thread.join(10)
    rec.frame(fs[1])  # after the failure: counted, nothing waits for a writer that is gone
    rec.close()
    st = rec.status()
    assert st.error == "OSError: disk full" and st.dropped == 1 and not rec.behind()
    codes = [a["code"] for a in recording_alarms(st)]
    assert codes == ["recording_failed", "recording_dropped"]


def test_not_a_recording(tmp_path):
    bad = tmp_path / "x.sqlite"
    bad.write_text("hello")
    with pytest.raises(RecordingError, match="not a drilltwin recording"):
        Recording(bad)
    with pytest.raises(RecordingError, match="no such file"):
        Recording(tmp_path / "none.sqlite")
    con = sqlite3.connect(tmp_path / "new.sqlite")
    con.execute("CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT)")
    con.execute("INSERT INTO meta VALUES ('schema_version', '99')")
    con.commit()
    con.close()
    with pytest.raises(RecordingError, match="schema version 99"):
        Recording(tmp_path / "new.sqlite")


@pytest.mark.slow
def test_kill_9_of_serve_at_x50_loses_at_most_a_second(tmp_path):
    """A real `drilltwin serve --speed 50 --record DIR`, killed with SIGKILL mid-run: the
    recording opens cleanly, holds every tick from the start without a gap, and every Frame the
    live feed delivered that was stepped 1 s or more before the kill."""
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    rec_dir = tmp_path / "rec"
    cmd = [sys.executable, "-m", "server.cli", "serve", "--speed", "50", "--port", str(port)]
    cmd += ["--viser-port", "0", "--record", str(rec_dir)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    srv = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    got: list = []
    stop = threading.Event()
    reader = threading.Thread(target=follow_feed, args=(base + "/api/feed", got, stop))
    try:
        state = wait_for(lambda: _get_json(base + "/api/state"), timeout=90, what="serve")
        reader.start()
        wait_for(lambda: got and got[-1][1]["frame"]["t_s"] > 300.0, timeout=60, what="a 300 s run")
        status = _get_json(base + "/api/state")["status"]
        t_kill = time.time()
        os.kill(srv.pid, signal.SIGKILL)
        srv.wait(10)
    finally:
        stop.set()
        if srv.poll() is None:
            srv.kill()
            srv.wait(10)
        if reader.is_alive():
            reader.join(40)
    assert state["status"]["recording"] and status["recorder"]["error"] is None
    with Recording(status["recording"]) as r:
        assert r.integrity_ok()
        frames = {round(f.t_s, 6): f for f in r.frames()}
    t = np.array(sorted(frames))
    dt = r.info.dt_s
    assert t[0] == 0.0 and np.allclose(np.diff(t), dt)  # no tick missing
    delivered = [(st["wall_time_s"], st["frame"]) for _, st in got]  # stepped at, Frame
    due = [(w, f) for w, f in delivered if w <= t_kill - 1.0]
    assert len(due) > 50
    missing = [f["t_s"] for _, f in due if round(f["t_s"], 6) not in frames]
    assert not missing, f"{len(missing)} Frames stepped > 1 s before the kill are not recorded"
    for _, f in due:
        mine = frames[round(f["t_s"], 6)]
        assert (mine.mode, float(mine.wob_n), float(mine.est_bit_md_m)) == (
            f["mode"],
            f["wob_n"],
            f["est_bit_md_m"],
        )
    print(
        f"recorded to t = {t[-1]:.1f} s; the feed's last Frame t = {delivered[-1][1]['t_s']:.1f} s"
    )


def _get_json(url: str):
    try:
        r = httpx.get(url, timeout=3)
        return r.json() if r.status_code == 200 else None
    except httpx.HTTPError:
        return None
