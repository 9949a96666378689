"""Sustained speed of the live service: how much simulated time a `drilltwin serve --speed N`
session covers per wall-clock second while it drills one whole run.

    python benchmarks/bench_live_speed.py [--speed 200] [--runs 2] [--before DIR]

Each run starts a real service process on free ports (S3 with full noise, the default
scenario; no browser connected, the 3-D scene still drawn), waits until the session is
running, then reads `/api/state` every 0.25 s until the run ends: the speed is the simulated
time between the second and the last-but-one reading over the wall time between them (the
build and the end are left out), with the median of the session's own `achieved_speed`
beside it. `--before DIR` runs a checkout of earlier code the same way, alternating with
this one's runs, so both see the same machine. Printed figures, not a test: on a shared
machine the load moves them, so compare the columns of one run.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
POLL_S = 0.25


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(code: Path, speed: float) -> tuple[float, float]:
    """(simulated s per wall s while running, median achieved_speed) of one whole run of a
    service started from `code`."""
    port, vport = free_port(), free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--speed", str(speed)]
    cmd += ["--port", str(port), "--viser-port", str(vport)]
    env = dict(os.environ, PYTHONPATH=str(code))
    proc = subprocess.Popen(
        cmd, cwd=code, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=5.0)
        readings = _readings(client, proc)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    (w0, t0, _), (w1, t1, _) = readings[1], readings[-2]
    achieved = [a for _, _, a in readings[1:-1] if a]
    return (t1 - t0) / (w1 - w0), statistics.median(achieved) if achieved else float("nan")


def _readings(client: httpx.Client, proc: subprocess.Popen) -> list[tuple[float, float, float]]:
    """(wall s, simulated s, achieved_speed) every POLL_S from the first running tick to the
    run's end."""
    start = time.monotonic()
    out: list[tuple[float, float, float]] = []
    while True:
        if proc.poll() is not None or time.monotonic() - start > 600:
            raise RuntimeError("the service stopped or the run did not end within 10 min")
        try:
            state = client.get("/api/state").json()
        except httpx.HTTPError:
            time.sleep(0.2)
            continue
        status = state["status"]
        if status["state"] == "running" and state["t_s"] > 0:
            out.append((time.perf_counter(), state["t_s"], status["achieved_speed"]))
        elif out:
            out.append((time.perf_counter(), state["t_s"], status["achieved_speed"]))
            if len(out) < 4:
                raise RuntimeError("the run ended before four readings: lower --speed")
            return out
        time.sleep(POLL_S)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, default=200.0, help="the service's --speed")
    ap.add_argument("--runs", type=int, default=2, help="whole runs per code")
    ap.add_argument("--before", type=Path, help="a checkout of earlier code, run alternately")
    args = ap.parse_args(argv)
    codes = {"now": ROOT} if args.before is None else {"before": args.before, "now": ROOT}
    got: dict[str, list[tuple[float, float]]] = {k: [] for k in codes}
    for _ in range(args.runs):
        for name, code in codes.items():
            got[name].append(one_run(code.resolve(), args.speed))
    print(f"drilltwin serve --speed {args.speed:g}, S3 noisy, {args.runs} whole run(s) each")
    for name, runs in got.items():
        covered = ", ".join(f"×{c:.0f}" for c, _ in runs)
        achieved = ", ".join(f"×{a:.0f}" for _, a in runs)
        print(
            f"  {name:7s} simulated / wall s while running: {covered}   achieved_speed: {achieved}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
