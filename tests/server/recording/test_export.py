"""Deliverables from a recording: the time series (UTC ms, ≥ 1 Hz, D-WIS-style names) and LAS 2.0."""

from __future__ import annotations

import csv
import datetime as dt
import subprocess
import sys

import lasio
import numpy as np
import pytest

from server.outputs.survey_files import read_survey_csv
from server.recording.export import COLUMNS, iso_utc
from server.recording.store import Recorder
from sim_core.twin import Twin
from tests.conftest import ROOT, _load


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.sqlite"
    twin = Twin(_load("s3-competition-surveys"), seed=2)
    with Recorder(path, {"note": "test"}, info=twin.info, start_utc_s=1.8e9) as rec:
        for _ in range(2500):  # through the pilot hole, surveys on the way
            rec.frame(twin.step())
    return path


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "server.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )


def test_export_writes_files_csv_and_lasio_read(recording, tmp_path):
    r = _cli("export", str(recording), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    with (tmp_path / "drilling_timeseries.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [c for c, _ in COLUMNS]
    assert len(rows) == 2500
    t = [dt.datetime.fromisoformat(x["timestamp_utc_iso"].replace("Z", "+00:00")) for x in rows]
    assert rows[0]["timestamp_utc_iso"] == "2027-01-15T08:00:00.000Z"
    assert all(
        x["timestamp_utc_iso"].endswith("Z") and len(x["timestamp_utc_iso"]) == 24 for x in rows
    )
    gaps = np.diff([x.timestamp() for x in t])
    assert gaps.max() <= 1.0 and gaps.min() > 0  # ≥ 1 Hz, forward
    assert float(rows[-1]["hole_depth_m"]) > 0.09  # the pilot hole
    wob = np.array([float(x["wob_kN"]) for x in rows])
    assert 0.0 < wob.max() < 0.1  # tens of newtons, in kN
    las = lasio.read(tmp_path / "s3-competition-surveys_logs.las")
    assert las.version["VERS"].value == 2.0
    d = las.index
    assert d[0] >= 0 and np.allclose(np.diff(d), 0.001) and d[-1] > 0.09
    assert {"WOB", "RPM", "TORQ", "ROP", "INC", "AZI", "BDEP", "TIME"} <= set(las.keys())
    assert las.curves["WOB"].unit == "kN"
    assert np.all(np.diff(las["TIME"]) >= 0)  # the hole deepens with time
    header, stations = read_survey_csv(tmp_path / "survey.csv")
    assert len(stations) >= 2 and any("error" in k.lower() for k in header)
    assert "<html" in (tmp_path / "report.html").read_text()[:500].lower()


def test_iso_utc_to_the_millisecond():
    assert iso_utc(0.0) == "1970-01-01T00:00:00.000Z"
    assert iso_utc(1.8e9 + 0.1234) == "2027-01-15T08:00:00.123Z"


def test_replay_cli_prints_the_run(recording):
    r = _cli("replay", str(recording), "--print", "--speed", "1000")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) >= 200 and "TAG_ROCK" in r.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["replay", "nope.sqlite"], "no such file"),
        (["export", "nope.sqlite", "--out", "x"], "no such file"),
    ],
)
def test_bad_recording_exit_2(args, needle):
    r = _cli(*args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_replay_serves_the_recorded_frames_exactly(recording):
    import os
    import time

    import httpx

    from server.recording.store import Recording
    from server.riglink.testing import free_port
    from server.schema import frame_to_wire

    port = free_port()
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "server.cli",
            "replay",
            str(recording),
            "--speed",
            "100",
            "--port",
            str(port),
            "--viser-port",
            "0",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 90
        state = None
        while time.monotonic() < deadline:
            try:
                state = httpx.get(base + "/api/state", timeout=3).json()
                if state["status"]["tick"] >= 2500:  # every recorded Frame played
                    break
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.3)
        assert state is not None and state["status"]["tick"] == 2500, state and state["status"]
        served = []
        since = -1.0
        while True:
            page = httpx.get(base + f"/api/frames?since={since}&limit=1000", timeout=10).json()
            served += page["frames"]
            if page["next_since"] is None:
                break
            since = page["next_since"]
        r = httpx.post(base + "/api/actions/jam", json={}, timeout=10)
        assert r.status_code == 409
    finally:
        p.terminate()
        p.wait(20)
    with Recording(recording) as rec:
        recorded = [frame_to_wire(f) for f in rec.frames()]
    assert served == recorded
