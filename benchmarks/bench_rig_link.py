"""Rig-link latency and CPU: sample sent by `drilltwin emulate-rig` → accepted by the link.

    python benchmarks/bench_rig_link.py [--seconds 20] [--speed 1] [--protocols opcua wits0 json]

For each protocol the emulator runs in a child process at real time × `--speed` (×1 = 10 Hz,
×10 = 100 Hz); the link runs in this process. Latency = the wall clock when the link accepted a
sample minus the wall clock when the emulator sent it: the rig clock runs at × speed from the
emulator's start (read from its truth log), so a sample stamped `utc` left at
`start + (utc − start)/speed`; both processes read the same machine clock. CPU = process CPU time over wall time, for this process
(the link's I/O thread; the main thread sleeps) and for the emulator (its twin, encoding and
server). Figures are from a shared machine: read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.riglink.connect import open_link  # noqa: E402
from server.riglink.testing import EmulatorProcess  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402


def _proc_cpu_s(pid: int) -> float:
    """utime + stime of a process, s (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    import os

    tick = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / tick


def _pct(xs: list[float], q: float) -> float:
    return statistics.quantiles(xs, n=100)[q - 1] if len(xs) >= 2 else float("nan")


def bench(protocol: str, seconds: float, speed: float) -> dict:
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    rx: list[tuple[float, float]] = []  # (wall when accepted, rig time)
    log = Path(tempfile.mkdtemp()) / "truth.jsonl"
    with EmulatorProcess(protocol, "--speed", f"{speed:g}", truth_log=log) as emu:
        link = open_link(emu.url, sc)
        link.listeners.append(lambda m: rx.append((time.time(), m.utc_s)))
        link.start(wait_s=20)
        try:
            link.reset(wait_s=30)
            first = json.loads(log.read_text().splitlines()[0])
            start = first["utc_s"] - first["t_s"]
            time.sleep(1.0)  # settle
            rx.clear()
            c0, e0, w0 = time.process_time(), _proc_cpu_s(emu.proc.pid), time.monotonic()
            time.sleep(seconds)
            c1, e1, w1 = time.process_time(), _proc_cpu_s(emu.proc.pid), time.monotonic()
            st = link.status()
        finally:
            link.stop()
    wall = w1 - w0
    ms = [1000.0 * (t_rx - (start + (utc - start) / speed)) for t_rx, utc in rx]
    return {
        "protocol": protocol,
        "samples": len(ms),
        "rate_hz": len(ms) / wall,
        "p50_ms": statistics.median(ms) if ms else float("nan"),
        "p95_ms": _pct(ms, 95),
        "link_cpu_pct": 100.0 * (c1 - c0) / wall,
        "emulator_cpu_pct": 100.0 * (e1 - e0) / wall,
        "rejected": st.rejected,
        "dropped": st.dropped,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--speed", type=float, default=1.0, help="×1 = 10 samples/s, ×10 = 100")
    ap.add_argument("--protocols", nargs="+", default=["opcua", "wits0", "json"])
    args = ap.parse_args()
    print(f"rig link, sample → accepted, {10 * args.speed:g} samples/s, {args.seconds:g} s each")
    print(
        f"{'protocol':<9} {'samples':>7} {'rate/s':>7} {'p50 ms':>7} {'p95 ms':>7} "
        f"{'link CPU %':>10} {'emulator CPU %':>14} {'rejected':>8} {'dropped':>7}"
    )
    for p in args.protocols:
        r = bench(p, args.seconds, args.speed)
        print(
            f"{r['protocol']:<9} {r['samples']:>7} {r['rate_hz']:>7.1f} {r['p50_ms']:>7.2f} "
            f"{r['p95_ms']:>7.2f} {r['link_cpu_pct']:>10.1f} {r['emulator_cpu_pct']:>14.1f} "
            f"{r['rejected']:>8} {r['dropped']:>7}"
        )


if __name__ == "__main__":
    main()
