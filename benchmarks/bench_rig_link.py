"""Rig-link latency to the display and server CPU: `emulate-rig` → `serve --rig` → live feed.

    python benchmarks/bench_rig_link.py [--seconds 15] [--rates 10 100] [--protocols opcua wits0 json]

For each protocol and sample rate, `drilltwin emulate-rig` runs in one process (10 samples/s at
×1; 100 samples/s at ×10, its rig clock then running ten times as fast) and `drilltwin serve
--rig URL` (with the 3-D view) in another; this process reads the live feed (/api/feed, what
the rig-floor page reads). Latency = the wall clock when a live state arrived here minus the
wall clock when the emulator sent the sample its Frame was made from (matched by WOB and string
position in the emulator's truth log; the rig clock reads `origin + speed × (wall − origin)`,
so a sample stamped `utc` left at `origin + (utc − origin)/speed`; all processes read the same
machine clock). It includes the server's loop period (the feed publishes at 20 Hz). Server CPU
= the serve process's CPU time (all threads: link, session, scene, web) over wall time, and the
emulator's likewise. Figures are from a shared machine: read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.riglink.testing import EmulatorProcess, read_truth_log, serve_rig  # noqa: E402
from server.testing import follow_feed  # noqa: E402


def _proc_cpu_s(pid: int) -> float:
    """utime + stime of a process, s (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _pct(xs: list[float], q: int) -> float:
    return statistics.quantiles(xs, n=100)[q - 1] if len(xs) >= 2 else float("nan")


def _key(wob: float, hm: float) -> tuple[float, float]:
    return round(wob, 6), round(hm, 6)


def _wait_state(base: str, timeout: float) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            st = httpx.get(base + "/api/state", timeout=3).json()
            if st.get("frame"):
                return st
        except (httpx.HTTPError, ValueError):
            pass
        time.sleep(0.2)
    raise RuntimeError("serve --rig did not come up")


def bench(protocol: str, rate_hz: float, seconds: float) -> dict:
    speed = rate_hz / 10.0
    log = Path(tempfile.mkdtemp()) / "truth.jsonl"
    with EmulatorProcess(protocol, "--speed", f"{speed:g}", truth_log=log) as emu:
        srv, base = serve_rig(emu.url)
        got: list = []
        stop = threading.Event()
        reader = threading.Thread(
            target=follow_feed, args=(base + "/api/feed", got, stop), daemon=True
        )
        try:
            _wait_state(base, 120)
            reader.start()
            time.sleep(2.0)  # settle
            got.clear()
            s0, e0, w0 = _proc_cpu_s(srv.pid), _proc_cpu_s(emu.proc.pid), time.monotonic()
            time.sleep(seconds)
            s1, e1, w1 = _proc_cpu_s(srv.pid), _proc_cpu_s(emu.proc.pid), time.monotonic()
            status = httpx.get(base + "/api/state", timeout=5).json()["status"]
        finally:
            stop.set()
            srv.terminate()
            srv.wait(20)
            reader.join(10)
        recs = read_truth_log(log)
    origin = emu.clock_origin  # the rig clock reads origin + speed × (wall − origin)
    sent_at = {
        _key(r["sent"]["wob_n"], r["sent"]["hm_pos_m"]): origin + (r["utc_s"] - origin) / speed
        for r in recs
    }
    ms = []
    for t_rx, st in got:
        f = st["frame"]
        t_sent = sent_at.get(_key(f["wob_n"], f["hm_pos_m"]))
        if t_sent is not None:
            ms.append(1000.0 * (t_rx - t_sent))
    wall = w1 - w0
    mirror = status["mirror"]
    return {
        "protocol": protocol,
        "rate": rate_hz,
        "states": len(got),
        "matched": len(ms),
        "p50_ms": statistics.median(ms) if ms else float("nan"),
        "p95_ms": _pct(ms, 95),
        "server_cpu_pct": 100.0 * (s1 - s0) / wall,
        "emulator_cpu_pct": 100.0 * (e1 - e0) / wall,
        "link_rate": mirror["rate_hz"],
        "connected": mirror["connected"],
        "rejected": mirror["rejected"],
        "dropped": mirror["dropped"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--rates", type=float, nargs="+", default=[10.0, 100.0], help="samples/s")
    ap.add_argument("--protocols", nargs="+", default=["opcua", "wits0", "json"])
    args = ap.parse_args()
    print(f"rig sample → live feed (the display), {args.seconds:g} s each")
    print(
        f"{'protocol':<9} {'rate/s':>6} {'link/s':>6} {'states':>6} {'matched':>7} "
        f"{'p50 ms':>7} {'p95 ms':>7} {'server CPU %':>12} {'emulator CPU %':>14} "
        f"{'rejected':>8} {'dropped':>7}"
    )
    for rate in args.rates:
        for p in args.protocols:
            r = bench(p, rate, args.seconds)
            print(
                f"{r['protocol']:<9} {r['rate']:>6.0f} {r['link_rate']:>6.1f} {r['states']:>6} "
                f"{r['matched']:>7} {r['p50_ms']:>7.1f} {r['p95_ms']:>7.1f} "
                f"{r['server_cpu_pct']:>12.1f} {r['emulator_cpu_pct']:>14.1f} "
                f"{r['rejected']:>8} {r['dropped']:>7}",
                flush=True,
            )
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
