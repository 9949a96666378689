"""Soak benchmark: a real `drilltwin serve --loop` for a long time under live-feed load, with a
new run started again and again — does it leak, drop, slow down or stop?

    python benchmarks/bench_soak.py                                 # 30 min, 20 clients, ×50
    python benchmarks/bench_soak.py --duration 180 --restart-every 20   # a 3-minute check

Starts the service as a subprocess on free ports (`--loop`, so the session drills for the whole
window), connects N clients to the SSE feed, and every `--restart-every` seconds starts a new run
(POST /api/actions/reset: a new Twin is built and swapped in). Every `--sample-every` seconds it
samples the server's resident memory (VmRSS, all threads), its thread count and /api/health.
The server's log goes to a file (a pipe nobody reads would fill and stall the server). Prints:

- RSS: after the warm-up, at the end, the growth, and the slope over the second half of the
  window (MB/h; a leak shows as a slope that does not flatten); threads at the start, the end
  and the most (a build thread that never ends shows as a count that climbs);
- drops: gaps in the publication numbers seen by the clients and the server's dropped count;
- latency from the step of a frame to its arrival at a client, p50/p95, over the first and the
  last fifth of the window (slowing down shows as a later p95 above the first);
- frames per client per second, runs started, the achieved speed, and whether the session is
  still stepping at the end (the tick advanced within 15 s of the window's end: a run may be
  holding between loops for a few seconds); errors and tracebacks in the server's log.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench_live_feed import Client, cpu_seconds, free_port, run_client  # noqa: E402

START_TIMEOUT_S = 600.0  # a niced start-up on a loaded machine imports slowly, s


def _proc_status(pid: int, key: str) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return float(line.split()[1])
    return float("nan")


def rss_mb(pid: int) -> float:
    """Resident memory of a process, MB (VmRSS from /proc)."""
    return _proc_status(pid, "VmRSS") / 1024.0


def threads(pid: int) -> int:
    """Threads of a process (from /proc)."""
    return int(_proc_status(pid, "Threads"))


def start_service(speed: float, log_path: Path) -> tuple[subprocess.Popen, str]:
    port, vport = free_port(), free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--port", str(port)]
    cmd += ["--viser-port", str(vport), "--speed", str(speed), "--loop"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    log_file = log_path.open("wb")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log_file, stderr=subprocess.STDOUT)
    log_file.close()  # the child holds its own copy
    url = f"http://127.0.0.1:{port}"
    t0 = time.monotonic()
    while True:
        try:
            if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        if proc.poll() is not None or time.monotonic() - t0 > START_TIMEOUT_S:
            err = log_path.read_text(errors="replace")[-4000:]
            how = (
                f"it exited with {proc.returncode}"
                if proc.poll() is not None
                else f"no answer in {START_TIMEOUT_S:.0f} s"
            )
            proc.kill()
            raise RuntimeError(f"the service did not start ({how}):\n{err}")
        time.sleep(0.2)


async def soak(url: str, pid: int, args) -> dict:
    clients = [Client() for _ in range(args.clients)]
    t_start = time.time() + args.warmup
    t_end = t_start + args.duration
    samples: list[tuple[float, float, int, dict]] = []
    restarts = {"asked": 0, "ok": 0, "refused": []}

    async def driver() -> None:
        next_restart = t_start + args.restart_every
        async with httpx.AsyncClient(base_url=url, timeout=60.0) as http:
            await asyncio.sleep(max(0.0, t_start - time.time()))
            while time.time() < t_end:
                now = time.time()
                health = (await http.get("/api/health")).json()
                samples.append((now, rss_mb(pid), threads(pid), health))
                if now >= next_restart:
                    next_restart += args.restart_every
                    restarts["asked"] += 1
                    r = await http.post("/api/actions/reset", json={})
                    if r.status_code == 200:
                        restarts["ok"] += 1
                    else:
                        restarts["refused"].append(r.status_code)
                await asyncio.sleep(min(args.sample_every, max(0.0, t_end - time.time())))

    cpu0 = cpu_seconds(pid)
    await asyncio.gather(*(run_client(url, c, t_start, t_end) for c in clients), driver())
    cpu1 = cpu_seconds(pid)
    return {"clients": clients, "samples": samples, "restarts": restarts, "cpu": cpu1 - cpu0}


def still_stepping(url: str, within_s: float = 15.0) -> tuple[bool, dict]:
    """Whether the session's tick moves (or a new run starts) within `within_s`; the last health."""
    h0 = httpx.get(url + "/api/health", timeout=10).json()
    t0 = time.monotonic()
    while True:
        time.sleep(0.5)
        h = httpx.get(url + "/api/health", timeout=10).json()
        if not h["thread_alive"]:
            return False, h
        if h["tick"] != h0["tick"] and h["stepping"]:
            return True, h
        if time.monotonic() - t0 > within_s:
            return False, h


def log_problems(log_path: Path) -> tuple[int, int, str]:
    """ERROR lines and tracebacks in the server's log, and the first of them."""
    lines = log_path.read_text(errors="replace").splitlines()
    errors = [ln for ln in lines if "ERROR" in ln]
    tracebacks = sum(ln.startswith("Traceback") for ln in lines)
    return len(errors), tracebacks, (errors[0][:300] if errors else "")


def figures(got: dict, args, h_end: tuple[dict, bool], state: dict, log: tuple) -> dict:
    clients, samples = got["clients"], got["samples"]
    t = np.array([s[0] for s in samples])
    rss = np.array([s[1] for s in samples])
    nthreads = np.array([s[2] for s in samples])
    half = t >= t[0] + (t[-1] - t[0]) / 2
    slope = float(np.polyfit((t[half] - t[0]) / 3600.0, rss[half], 1)[0]) if half.sum() > 2 else 0.0
    arrivals = np.concatenate([np.array(c.arrivals) for c in clients])
    lat = np.concatenate([np.array(c.latencies) for c in clients]) * 1000.0
    t0, t1 = arrivals.min(), arrivals.max()
    fifth = (t1 - t0) / 5
    early, late = lat[arrivals <= t0 + fifth], lat[arrivals >= t1 - fifth]
    h2, stepping = h_end
    return {
        "duration_s": args.duration,
        "clients": args.clients,
        "speed_requested": args.speed,
        "restart_every_s": args.restart_every,
        "rss_mb_start": float(rss[0]),
        "rss_mb_end": float(rss[-1]),
        "rss_mb_max": float(rss.max()),
        "rss_growth_mb": float(rss[-1] - rss[0]),
        "rss_slope_second_half_mb_per_h": slope,
        "gaps_seen_by_clients": int(sum(c.gaps for c in clients)),
        "server_dropped": int(h2["dropped"]),
        "threads_start": int(nthreads[0]),
        "threads_end": int(nthreads[-1]),
        "threads_max": int(nthreads.max()),
        "latency_ms_p50": float(np.percentile(lat, 50)),
        "latency_ms_p95": float(np.percentile(lat, 95)),
        "latency_ms_p95_first_fifth": float(np.percentile(early, 95)) if len(early) else None,
        "latency_ms_p95_last_fifth": float(np.percentile(late, 95)) if len(late) else None,
        "frames_per_client_per_s_mean": float(np.mean([c.count for c in clients]) / args.duration),
        "restarts_asked": got["restarts"]["asked"],
        "restarts_ok": got["restarts"]["ok"],
        "restarts_refused": got["restarts"]["refused"],
        "runs_started": int(state["status"]["run_id"]),
        "speed_achieved_end": state["status"]["achieved_speed"],
        "server_cpu_pct_of_one_core": 100.0 * got["cpu"] / (args.duration + args.warmup),
        "still_stepping": stepping,
        "thread_alive": bool(h2["thread_alive"]),
        "log_error_lines": log[0],
        "log_tracebacks": log[1],
        "log_first_error": log[2],
        "machine_cpus": os.cpu_count(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=1800.0, help="measured window, s")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--speed", type=float, default=50.0)
    ap.add_argument("--restart-every", type=float, default=60.0, help="a new run every … s")
    ap.add_argument("--sample-every", type=float, default=5.0, help="RSS and health, s")
    ap.add_argument("--warmup", type=float, default=5.0, help="connected but not measured, s")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)

    log_path = Path(tempfile.mkdtemp(prefix="soak-")) / "server.log"
    proc, url = start_service(args.speed, log_path)
    try:
        got = asyncio.run(soak(url, proc.pid, args))
        stepping, h2 = still_stepping(url)
        state = httpx.get(url + "/api/state", timeout=10).json()
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    res = figures(got, args, (h2, stepping), state, log_problems(log_path))
    print(
        f"soak: {args.clients} clients × {args.duration:.0f} s at ×{args.speed:g}, "
        f"a new run every {args.restart_every:g} s"
    )
    print(
        f"  RSS {res['rss_mb_start']:.0f} → {res['rss_mb_end']:.0f} MB (max {res['rss_mb_max']:.0f};"
        f" growth {res['rss_growth_mb']:+.1f} MB; second half {res['rss_slope_second_half_mb_per_h']:+.1f} MB/h)"
    )
    print(
        f"  drops: {res['gaps_seen_by_clients']} gaps seen by clients, "
        f"{res['server_dropped']} dropped by the server"
    )
    print(
        f"  latency p50 {res['latency_ms_p50']:.1f} ms, p95 {res['latency_ms_p95']:.1f} ms "
        f"(first fifth {res['latency_ms_p95_first_fifth']:.1f}, last fifth "
        f"{res['latency_ms_p95_last_fifth']:.1f})"
    )
    print(
        f"  {res['frames_per_client_per_s_mean']:.1f} frames / client / s; runs started "
        f"{res['runs_started']} ({res['restarts_ok']}/{res['restarts_asked']} resets answered 200)"
        f"; achieved ×{res['speed_achieved_end']:g}; server CPU "
        f"{res['server_cpu_pct_of_one_core']:.0f} % of one core"
    )
    print(f"  threads {res['threads_start']} → {res['threads_end']} (max {res['threads_max']})")
    print(f"  still stepping at the end: {'yes' if res['still_stepping'] else 'NO'}")
    print(
        f"  server log ({log_path}): {res['log_error_lines']} ERROR lines, "
        f"{res['log_tracebacks']} tracebacks"
        + (f"; first: {res['log_first_error']}" if res["log_first_error"] else "")
    )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0 if res["still_stepping"] else 1


if __name__ == "__main__":
    sys.exit(main())
