"""`drilltwin serve --rig URL` against `drilltwin emulate-rig`, each in its own process.

For each protocol: the mirrored display's bit depth, WOB and inclination agree with the
emulator's simulated truth (within the sensor noise), and the mirrored twin's guidance equals a
twin's fed the same samples; killing the emulator raises the stale alarm within 3 s while the
service keeps publishing, a restart is reconnected within 10 s; jam, bent angle and speed are
refused; `kill -9` of the server leaves a recording that opens cleanly and holds everything up
to 1 s before the kill.
"""

from __future__ import annotations

import math
import os
import signal
import time

import httpx
import pytest

from server.recording.replay import ReplaySource
from server.recording.store import Recording
from server.riglink.testing import EmulatorProcess, read_truth_log, serve_rig
from server.session import mirror_scenario
from sim_core.config import load_scenario
from sim_core.twin import Twin
from tests.conftest import SCENARIOS
from tests.server.recording.test_store import same

pytestmark = pytest.mark.slow
SPEED = "2"


def _get(url: str):
    try:
        r = httpx.get(url, timeout=3)
        return r.json() if r.status_code == 200 else None
    except httpx.HTTPError:
        return None


def wait_until(fn, timeout: float, every: float = 0.1):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        got = fn()
        if got:
            return time.monotonic() - t0, got
        time.sleep(every)
    return None, None


def _truth(path):
    by_sent = {}
    for rec in read_truth_log(path):
        s = rec["sent"]
        by_sent[(round(s["wob_n"], 6), round(s["hm_pos_m"], 6))] = rec
    return by_sent


@pytest.mark.parametrize("protocol", ["wits0", "opcua", "json"])
def test_serve_mirrors_the_emulated_rig(protocol, tmp_path):
    sc = load_scenario(SCENARIOS / "s3-competition-noisy.yaml")
    log = tmp_path / "truth.jsonl"
    rec_dir = tmp_path / "rec"
    with EmulatorProcess(protocol, "--speed", SPEED, truth_log=log) as emu:
        srv, base = serve_rig(emu.url, "--record", str(rec_dir))
        try:
            dt, st = wait_until(lambda: (s := _get(base + "/api/state")) and s["frame"] and s, 90)
            assert st is not None, "serve --rig did not come up"
            assert st["status"]["source"] == f"rig {emu.url}"
            assert st["status"]["mirror"]["connected"] and st["frame"]["truth"] is None
            _, page = wait_until(
                lambda: (
                    (p := _get(base + "/api/frames?since=-1&limit=1000"))
                    and len(p["frames"]) >= 80
                    and p
                ),
                60,
            )
            assert page is not None, "fewer than 80 mirrored Frames in 60 s"
            frames = page["frames"]
            # the display agrees with the emulator's truth
            truth = _truth(log)
            tol_inc = math.sqrt(3) * (abs(sc.noise.acc_bias) + 4 * sc.noise.acc_noise)
            tol_inc += math.radians(sc.bha.bent_angle_deg)  # the hole's direction vs the tool's
            matched = 0
            for f in frames:
                rec = truth.get((round(f["wob_n"], 6), round(f["hm_pos_m"], 6)))
                if rec is None:
                    continue
                matched += 1
                tr = rec["truth"]
                assert f["est_bit_md_m"] == pytest.approx(tr["bit_md_m"], abs=1e-5)
                assert f["wob_n"] == pytest.approx(tr["wob_n"], abs=4 * sc.noise.wob_noise_n + 1e-5)
                assert abs(f["est_inc_rad"] - tr["inc_rad"]) < tol_inc
            assert matched >= 0.9 * len(frames), (matched, len(frames))
            # what only makes sense in simulation is refused, with the reason
            for path, body in (
                ("jam", {}),
                ("bent-angle", {"bent_angle_deg": 5.1}),
                ("speed", {"speed": 5}),
            ):
                r = httpx.post(f"{base}/api/actions/{path}", json=body, timeout=10)
                assert r.status_code == 409, (path, r.text)
            # the rig goes away: stale alarm within 3 s, the service keeps publishing
            seq0 = _get(base + "/api/state")["seq"]
            emu.kill()
            t_stale, st = wait_until(
                lambda: (
                    (s := _get(base + "/api/state"))
                    and any(a["code"] == "rig_link_stale" for a in s["alarms"])
                    and s
                ),
                8,
                every=0.05,
            )
            assert t_stale is not None and t_stale <= 3.0, t_stale
            assert _get(base + "/api/health") is not None
            _, st = wait_until(
                lambda: (s := _get(base + "/api/state")) and s["seq"] > seq0 + 1 and s, 5
            )
            assert st is not None
            # it comes back: reconnected within 10 s, the twin steps again
            n0 = st["status"]["tick"]
            emu.start()
            t_back, st = wait_until(
                lambda: (
                    (s := _get(base + "/api/state"))
                    and s["status"]["mirror"]["connected"]
                    and s["status"]["tick"] > n0 + 2
                    and s
                ),
                15,
            )
            assert t_back is not None and t_back <= 10.0, t_back
            recording = st["status"]["recording"]
            n_back = st["status"]["tick"]
            samples_back = st["status"]["recorder"]["samples"]
            # the Frames after the reconnect are being committed: kill -9 in mid-stream, once
            # the recording holds well over 100 ticks of fresh samples (the outage's ticks
            # repeat the last one; a fast machine gets here after few ticks, and on a slow one
            # the rig sends fewer samples than the twin ticks, so both are counted)
            _, st = wait_until(
                lambda: (
                    (s := _get(base + "/api/state"))
                    and s["status"]["recorder"]["frames"] > n_back + 150
                    and s["status"]["recorder"]["samples"] > samples_back + 150
                    and s
                ),
                90,
            )
            assert st is not None
            t_kill = time.time()
            os.kill(srv.pid, signal.SIGKILL)
            srv.wait(10)
        finally:
            if srv.poll() is None:
                srv.kill()
                srv.wait(10)
    with Recording(recording) as rec:
        assert rec.integrity_ok() and rec.info.source == f"rig {emu.url}"
        last = rec.con.execute("SELECT max(wall_utc_s) FROM frames").fetchone()[0]
        assert t_kill - last <= 1.0, t_kill - last
        mirrored = list(rec.frames())
        # every sample a tick used is in the recording, from the run's first tick on (the
        # samples heard while the run was being built included)
        recorded = {(round(m.wob_n, 6), round(m.hm_pos_m, 6)) for _, m in rec.samples()}
        used = [(round(f.wob_n, 6), round(f.hm_pos_m, 6)) for f in mirrored]
        assert len(set(used)) > 100
        missing = [f.t_s for f, u in zip(mirrored, used, strict=True) if u not in recorded]
        assert not missing, f"{len(missing)} ticks' samples are not in the recording"
        # the same samples through a twin give the same guidance, tick for tick
        twin = Twin(mirror_scenario(rec.info.scenario), source=ReplaySource(rec, use="frames"))
        for f in mirrored[:300]:
            g = twin.step()
            assert g.t_s == f.t_s and g.mode == f.mode
            assert same(g.guidance, f.guidance) and same(g.est_pos_i, f.est_pos_i)
