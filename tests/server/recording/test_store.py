"""Recording to SQLite: exact round trip of Frames and samples, replay, and kill -9."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from server.recording.codec import dumps, loads
from server.recording.replay import FrameReplay, ReplaySource
from server.recording.store import Recorder, Recording, RecordingError
from sim_core.plant import Command
from sim_core.twin import Twin
from tests.conftest import ROOT, _load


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
        assert r.schema_version == 1 and r.run["seed"] == 3 and r.integrity_ok()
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


CHILD = """
import sys, time
from server.recording.store import Recorder
from sim_core.config import load_scenario
from sim_core.twin import Twin
sc = load_scenario(sys.argv[2])
twin = Twin(sc, seed=1)
rec = Recorder(sys.argv[1], {"scenario": sc.name})
print("recording", flush=True)
while True:  # ×20 real time: 200 Frames a second
    f = twin.step()
    rec.frame(f)
    time.sleep(sc.dt_s / 20)
"""


@pytest.mark.slow
def test_kill_9_loses_at_most_a_second(tmp_path):
    path = tmp_path / "killed.sqlite"
    scen = ROOT / "scenarios" / "s3-competition-noisy.yaml"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), str(scen)], stdout=subprocess.PIPE, env=env
    )
    try:
        assert p.stdout.readline().strip() == b"recording"
        time.sleep(4.0)
        t_kill = time.time()
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
        p.stdout.close()
    with Recording(path) as r:
        assert r.integrity_ok()
        n = r.count()
        last_written = r.con.execute("SELECT max(wall_utc_s) FROM frames").fetchone()[0]
        frames = list(r.frames())
    assert n > 100 and len(frames) == n
    assert t_kill - last_written <= 1.0, t_kill - last_written
    t = np.array([f.t_s for f in frames])
    assert np.all(np.diff(t) > 0) and t[0] == pytest.approx(0.0, abs=0.2)
