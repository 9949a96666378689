"""Live-feed benchmark: N clients on the SSE feed of a real `drilltwin serve` process.

    python benchmarks/bench_live_feed.py                    # 20 clients, 60 s, speed 50
    python benchmarks/bench_live_feed.py --clients 5 --duration 10 --speed 100

Starts the service as a subprocess on free ports (with --loop, so the session keeps drilling for
the whole window: an S3 run is ~780 s of simulated time), connects the clients, and prints:
frames delivered per client per second, latency from the step of a frame to its arrival at the
client (p50/p95/max; same machine, same clock), gaps in the publication numbers (a gap = a
message dropped for that client), the server's CPU (all its threads, % of one core), the
achieved speed and whether the session is still stepping at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HEAD = re.compile(r'"seq":(\d+),"wall_time_s":([0-9.eE+-]+)')


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all threads), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Client:
    """Counts messages and new frames (a message repeats the last frame while the session holds
    between runs or is paused: those carry no step, so no latency is taken from them)."""

    def __init__(self) -> None:
        self.messages = 0
        self.count = 0  # messages carrying a newly stepped frame
        self.gaps = 0
        self.last_seq: int | None = None
        self.last_wall: float | None = None
        self.latencies: list[float] = []
        self.arrivals: list[float] = []

    def stepping_rate(self) -> float:
        """New frames per second over the time the session was stepping (gaps < 0.5 s)."""
        a = np.diff(np.array(self.arrivals))
        busy = a[a < 0.5].sum()
        return float((a < 0.5).sum() / busy) if busy > 0 else 0.0

    def take(self, data: str, now: float, measuring: bool) -> None:
        m = HEAD.search(data, 0, 120)
        if m is None:
            return
        seq, wall = int(m.group(1)), float(m.group(2))
        if self.last_seq is not None and seq > self.last_seq + 1:
            self.gaps += seq - self.last_seq - 1
        self.last_seq = seq
        new = wall != self.last_wall
        self.last_wall = wall
        if measuring:
            self.messages += 1
            if new:
                self.count += 1
                self.latencies.append(now - wall)
                self.arrivals.append(now)


async def run_client(url: str, c: Client, t_start: float, t_end: float) -> None:
    async with (
        httpx.AsyncClient(timeout=httpx.Timeout(10.0, read=30.0)) as http,
        http.stream("GET", url + "/api/feed") as r,
    ):
        async for line in r.aiter_lines():
            now = time.time()
            if now >= t_end:
                return
            if line.startswith("data: "):
                c.take(line[6:], now, measuring=now >= t_start)


async def bench(url: str, n: int, duration: float, warmup: float) -> tuple[list[Client], float]:
    clients = [Client() for _ in range(n)]
    t_start = time.time() + warmup
    t_end = t_start + duration
    await asyncio.gather(*(run_client(url, c, t_start, t_end) for c in clients))
    return clients, duration


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--duration", type=float, default=60.0, help="measured window, s")
    ap.add_argument("--speed", type=float, default=50.0)
    ap.add_argument("--warmup", type=float, default=2.0, help="connected but not measured, s")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)

    port, vport = free_port(), free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--port", str(port)]
    cmd += ["--viser-port", str(vport), "--speed", str(args.speed), "--loop"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    try:
        t0 = time.monotonic()
        while True:
            try:
                if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if proc.poll() is not None or time.monotonic() - t0 > 60:
                print(proc.stderr.read().decode() if proc.stderr else "", file=sys.stderr)
                print("bench: the service did not start", file=sys.stderr)
                return 1
            time.sleep(0.2)

        cpu0, wall0 = None, None

        async def measured():
            nonlocal cpu0, wall0

            async def mark():
                nonlocal cpu0, wall0
                await asyncio.sleep(args.warmup)
                cpu0, wall0 = cpu_seconds(proc.pid), time.time()

            task = asyncio.create_task(mark())
            out = await bench(url, args.clients, args.duration, args.warmup)
            await task
            return out

        h0 = httpx.get(url + "/api/health").json()
        clients, duration = asyncio.run(measured())
        cpu1, wall1 = cpu_seconds(proc.pid), time.time()
        h1 = httpx.get(url + "/api/health").json()
        time.sleep(0.5)
        h2 = httpx.get(url + "/api/health").json()
        state = httpx.get(url + "/api/state").json()
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()

    rates = np.array([c.count / duration for c in clients])
    msg_rates = np.array([c.messages / duration for c in clients])
    step_rates = np.array([c.stepping_rate() for c in clients])
    lat = np.concatenate([np.array(c.latencies) for c in clients]) * 1000.0
    gaps = sum(c.gaps for c in clients)
    cpu_pct = 100.0 * (cpu1 - cpu0) / (wall1 - wall0)
    stepping = h2["tick"] > h1["tick"] and h2["thread_alive"]
    res = {
        "clients": args.clients,
        "duration_s": duration,
        "speed_requested": args.speed,
        "speed_achieved": state["status"]["achieved_speed"],
        "frames_per_client_per_s_mean": float(rates.mean()),
        "frames_per_client_per_s_min": float(rates.min()),
        "messages_per_client_per_s_mean": float(msg_rates.mean()),
        "frames_per_client_per_s_while_stepping": float(step_rates.mean()),
        "runs_started": int(state["status"]["run_id"]),
        "latency_ms_p50": float(np.percentile(lat, 50)),
        "latency_ms_p95": float(np.percentile(lat, 95)),
        "latency_ms_max": float(lat.max()),
        "gaps_seen_by_clients": int(gaps),
        "server_dropped": int(h1["dropped"]),
        "server_cpu_pct_of_one_core": cpu_pct,
        "ticks_stepped": int(h1["tick"] - h0["tick"]),
        "still_stepping": bool(stepping),
        "machine_cpus": os.cpu_count(),
    }
    print(f"live feed: {args.clients} clients × {duration:.0f} s at speed ×{args.speed:g}")
    print(
        f"  frames / client / s   mean {res['frames_per_client_per_s_mean']:.1f}"
        f"   min {res['frames_per_client_per_s_min']:.1f}"
        f"   while stepping {res['frames_per_client_per_s_while_stepping']:.1f}"
    )
    print(
        f"  (over the window: {res['runs_started']} new runs started by --loop, each after a "
        f"hold; messages {res['messages_per_client_per_s_mean']:.1f} / client / s)"
    )
    print(
        f"  step → client latency p50 {res['latency_ms_p50']:.1f} ms   "
        f"p95 {res['latency_ms_p95']:.1f} ms   max {res['latency_ms_max']:.1f} ms"
    )
    print(
        f"  dropped               {res['gaps_seen_by_clients']} seen by clients, "
        f"{res['server_dropped']} counted by the server"
    )
    print(f"  server CPU            {cpu_pct:.0f} % of one core ({os.cpu_count()} cores)")
    print(
        f"  achieved speed        ×{res['speed_achieved']:.1f}"
        f"   still stepping: {'yes' if stepping else 'NO'}"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    ok = gaps == 0 and stepping
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
