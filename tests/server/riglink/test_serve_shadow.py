"""Shadow mode over loopback with real processes: `drilltwin emulate-rig` in one, `drilltwin
serve --rig` in another. The mirrored twin's model runs on the set-points the rig reports; on a
healthy rig its residuals stay small and nothing is alarmed; a sensor fault raises the shadow
alarm for that signal only.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import pytest

from server.riglink.testing import EmulatorProcess, free_port
from sim_core.config import ShadowConfig
from tests.conftest import ROOT
from tests.server.riglink.test_serve_mirror import _get, wait_until

pytestmark = pytest.mark.slow
SPEED = "3"
CFG = ShadowConfig()


def _mirror_frames(emu_url: str, run_s: float) -> tuple[list[dict], dict]:
    """Run `serve --rig` on the emulator for `run_s` of wall time; its Frames and last state."""
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    cmd = [sys.executable, "-m", "server.cli", "serve", "--rig", emu_url]
    cmd += ["--port", str(port), "--viser-port", "0"]
    srv = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    try:
        _, st = wait_until(lambda: (s := _get(base + "/api/state")) and s["frame"] and s, 90)
        assert st is not None, "serve --rig did not come up"
        time.sleep(run_s)
        frames = _get(base + "/api/frames?since=-1&limit=1000")["frames"]
        return frames, _get(base + "/api/state")
    finally:
        srv.terminate()
        srv.wait(10)


def _peak(frames: list[dict]) -> dict[str, float]:
    """Largest |residual mean| over full windows: WOB N, inclination °, depth m."""
    full = [f["shadow"] for f in frames if f["t_s"] >= CFG.window_s]
    return {
        "wob": max(abs(s["mean_wob_n"]) for s in full),
        "inc": max(abs(math.degrees(s["mean_inc_rad"])) for s in full),
        "depth": max(abs(s["mean_depth_m"]) for s in full),
    }


def test_healthy_rig_small_residuals_no_alarm():
    with EmulatorProcess("opcua", "--speed", SPEED) as emu:
        frames, st = _mirror_frames(emu.url, 25.0)
    assert len(frames) >= 300  # ≥ 30 s of the rig's clock, into vertical drilling
    assert all(f["shadow"]["inputs"] == "setpoints" for f in frames)  # the rig's set-points
    assert sum(f["on_bottom"] for f in frames) >= 100  # the rig drills: WOB on, the hole deepens
    assert frames[-1]["est_md_m"] > frames[0]["est_md_m"] + 0.002
    peak = _peak(frames)
    # well inside the thresholds (healthy full runs in benchmarks/bench_shadow.py peak at
    # 3 N, 0.8°, 0 m)
    assert peak["wob"] < CFG.wob_threshold_n / 4, peak
    assert peak["inc"] < CFG.inc_threshold_deg, peak
    assert peak["depth"] < CFG.depth_threshold_m / 4, peak
    assert not any(f["shadow"]["alarms"] for f in frames)
    assert not any(a["code"].startswith("shadow_") for a in st["alarms"])
    assert st["status"]["shadow"]["wob"]["threshold"] == CFG.wob_threshold_n


@pytest.mark.parametrize(
    ("protocol", "fault", "signal"), [("opcua", "wob_bias", "wob"), ("json", "inc_drift", "inc")]
)
def test_sensor_fault_alarms_that_signal_only(protocol, fault, signal, tmp_path):
    log = tmp_path / "truth.jsonl"
    args = ("--speed", SPEED, "--fault", fault, "--fault-every", "300")  # at 30 s, then stays
    with EmulatorProcess(protocol, *args, truth_log=log) as emu:
        frames, _ = _mirror_frames(emu.url, 30.0)
    sent = [json.loads(line) for line in log.read_text().splitlines()]
    k_fault = next(r["k"] for r in sent if r["fault"] == fault)
    by_sent = {(round(r["sent"]["wob_n"], 6), round(r["sent"]["hm_pos_m"], 6)): r for r in sent}
    k_of = [by_sent.get((round(f["wob_n"], 6), round(f["hm_pos_m"], 6))) for f in frames]
    matched = [(r["k"], f) for r, f in zip(k_of, frames, strict=True) if r is not None]
    assert len(matched) >= 0.9 * len(frames)
    before = [f for k, f in matched if k < k_fault]
    after = [f for k, f in matched if k >= k_fault]
    assert len(before) >= 50 and len(after) >= 100, (len(before), len(after))
    assert not any(f["shadow"]["alarms"] for f in before)
    t0 = after[0]["t_s"]
    first = next(f["t_s"] for f in after if f["shadow"]["alarms"])
    assert first - t0 < CFG.horizon_s, first - t0
    # that signal only, within the horizon after the first alarm (a drift left to grow past
    # ~3° also pulls the EKF's bias estimate and, some 15 s on, the azimuth residual)
    soon = [f for f in after if f["t_s"] < first + CFG.horizon_s]
    raised = {a for f in soon for a in f["shadow"]["alarms"]}
    assert raised == {signal}, raised
    if fault == "wob_bias":  # a load-cell offset touches nothing else, however long it lasts
        assert {a for f in after for a in f["shadow"]["alarms"]} == {"wob"}
