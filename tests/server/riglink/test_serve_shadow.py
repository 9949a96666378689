"""Shadow mode over loopback with real processes: `drilltwin emulate-rig` in one, `drilltwin
serve --rig` in another. The mirrored twin's model runs on the set-points the rig reports; on a
healthy rig its residuals stay small and nothing is alarmed; a sensor fault raises the shadow
alarm for that signal only.
"""

from __future__ import annotations

import math
import time

import pytest

from server import resources
from server.riglink.connect import open_link
from server.riglink.mirror import MirrorSource
from server.riglink.testing import EmulatorProcess, read_truth_log, serve_rig
from server.session import mirror_scenario
from sim_core.config import ShadowConfig, load_scenario
from sim_core.twin import Twin
from tests.server.riglink.test_serve_mirror import _get, wait_until

pytestmark = pytest.mark.slow
SPEED = "2"
CFG = ShadowConfig()


def _all_frames(base: str) -> list[dict]:
    frames, since = [], -1.0
    while True:
        page = _get(f"{base}/api/frames?since={since}&limit=1000")
        frames += page["frames"]
        if not page["frames"] or page["next_since"] is None:
            return frames
        since = page["next_since"]


def _ticks(where: dict) -> int:
    st = _get(where["url"] + "/api/state") if "url" in where else None
    return st["status"]["tick"] if st else 0


def _mirror_frames(emu_url: str, done, where: dict) -> tuple[list[dict], dict]:
    """Run `serve --rig` on the emulator until `done()`; its Frames and last state."""
    srv, base = serve_rig(emu_url)
    where["url"] = base
    try:
        _, st = wait_until(lambda: (s := _get(base + "/api/state")) and s["frame"] and s, 120)
        assert st is not None, "serve --rig did not come up"
        t, _ = wait_until(done, 180, every=0.5)
        assert t is not None
        return _all_frames(base), _get(base + "/api/state")
    finally:
        srv.terminate()
        srv.wait(10)


def _samples(log) -> int:
    """Samples the emulator has sent so far (its truth log's lines)."""
    return log.read_text().count("\n") if log.exists() else 0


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
        base = {}
        frames, st = _mirror_frames(emu.url, lambda: _ticks(base) >= 400, base)
    assert len(frames) >= 400  # ≥ 40 s of the rig's clock, into vertical drilling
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


def _mirror_in_process(url: str, done) -> list:
    """A mirroring twin on a link in this process (it is up in a moment, before the fault)."""
    sc = load_scenario(resources.bundled_scenarios()[resources.DEFAULT_SCENARIO])
    link = open_link(url, sc)
    link.start(wait_s=15)
    frames = []
    try:
        source = MirrorSource(link, sc.dt_s)
        twin = Twin(mirror_scenario(sc), source=source)
        deadline = time.monotonic() + 240
        while not done() and time.monotonic() < deadline:
            for _ in range(source.ticks_due()):
                frames.append(twin.step())
            time.sleep(0.02)
        assert done(), "the emulator did not get that far"
        return frames
    finally:
        link.stop()


@pytest.mark.parametrize(
    ("protocol", "fault", "signal"), [("opcua", "wob_bias", "wob"), ("json", "inc_drift", "inc")]
)
def test_sensor_fault_alarms_that_signal_only(protocol, fault, signal, tmp_path):
    log = tmp_path / "truth.jsonl"
    every = 300  # the fault comes at 30 s of the rig's clock, then stays
    args = ("--speed", SPEED, "--fault", fault, "--fault-every", str(every))
    with EmulatorProcess(protocol, *args, truth_log=log) as emu:
        frames = _mirror_in_process(emu.url, lambda: _samples(log) > every + 250)
    sent = read_truth_log(log)
    k_fault = next(r["k"] for r in sent if r["fault"] == fault)
    by_sent = {(round(r["sent"]["wob_n"], 6), round(r["sent"]["hm_pos_m"], 6)): r for r in sent}
    k_of = [by_sent.get((round(f.wob_n, 6), round(f.hm_pos_m, 6))) for f in frames]
    matched = [(r["k"], f.shadow) for r, f in zip(k_of, frames, strict=True) if r is not None]
    assert len(matched) >= 0.9 * len(frames)
    before = [(k, s) for k, s in matched if k < k_fault]
    after = [(k, s) for k, s in matched if k >= k_fault]
    assert len(before) >= 50 and len(after) >= 200, (len(before), len(after))
    assert all(s.inputs == "setpoints" for _, s in matched)
    assert not any(s.alarms for _, s in before)
    k_first = next(k for k, s in after if s.alarms)
    assert (k_first - k_fault) * 0.1 < CFG.horizon_s, k_first - k_fault
    # that signal only, within the horizon after the first alarm (a drift left to grow past
    # ~3° also pulls the EKF's bias estimate and, some 15 s on, the azimuth residual)
    soon = [s for k, s in after if k < k_first + CFG.horizon_s / 0.1]
    raised = {a for s in soon for a in s.alarms}
    assert raised == {signal}, raised
    if fault == "wob_bias":  # a load-cell offset touches nothing else, however long it lasts
        assert {a for _, s in after for a in s.alarms} == {"wob"}
