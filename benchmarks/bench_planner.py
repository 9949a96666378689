"""Speed of `drilltwin plan`: a 300-run sweep (5 bent angles × 3 path methods × 2 controllers ×
10 seeds on S3 with full noise, plus the 5 floor solves) on the local pool; the scaling from 1 to
2 workers and the local pool against a local Ray head, on a smaller sweep.

    python benchmarks/bench_planner.py [--seeds 10] [--workers 2] [--scaling-seeds 2] [--no-ray]

Every sweep starts from an empty cache (each run is computed). Prints the wall time, runs per
second and runs per second per worker, the median wall time of one run inside a worker, and the
machine's load average (the machine may be shared: read the figures with it). The aim for the
300-run sweep on two cores is ≤ 2 minutes.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.planner.executors import LocalPool, RayExecutor  # noqa: E402
from server.planner.planner import Planner  # noqa: E402
from server.planner.request import parse_request  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402

RAY_ENV = {"RAY_AUTH_MODE": "disabled", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


def request(seeds: int) -> dict:
    base = load_scenario(ROOT / "scenarios/s3-competition-noisy.yaml")
    return {
        "scenario": base.model_dump(mode="json"),
        "bent_angles": [3, 4, 5.1, 6, 8],
        "paths": ["spline", "circle", "nmpc"],
        "controllers": ["pid", "mpc"],
        "seeds": seeds,
        "screen_seeds": seeds,  # one stage: exactly options × seeds runs
        "top_k": 1,
    }


def sweep(label: str, executor, seeds: int) -> dict:
    settings = parse_request(request(seeds))
    with tempfile.TemporaryDirectory() as out:
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        p = Planner(settings, executor, out)
        try:
            doc = p.run()
        finally:
            executor.close()
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
    runs = len(doc["runs"])
    per_run = statistics.median(r["wall_time_s"] for r in doc["runs"])
    w = doc["progress"]["workers"]
    row = {
        "label": label,
        "runs": runs,
        "workers": w,
        "wall_s": wall,
        "runs_s": runs / wall,
        "runs_s_worker": runs / wall / w,
        "run_median_s": per_run,
        "load": (load0, load1),
        "best": doc["recommended"]["option"]["key"] if doc["recommended"] else None,
    }
    print(
        f"{label:<28} {runs:>4} runs  {w} workers  wall {wall:7.1f} s  {row['runs_s']:.2f} runs/s "
        f"({row['runs_s_worker']:.2f} per worker)  one run {per_run:.2f} s  "
        f"load {load0:.1f}→{load1:.1f}  best {row['best']}",
        flush=True,
    )
    return row


def ray_head(port: int) -> subprocess.Popen:
    env = os.environ | RAY_ENV | {"PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        ["ray", "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--num-cpus", "2", "--include-dashboard=false", "--disable-usage-stats", "--block"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    for _ in range(180):
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                time.sleep(2.0)
                return proc
        except OSError:
            time.sleep(0.5)
    proc.terminate()
    raise SystemExit("the Ray head did not start")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10, help="seeds of the full sweep (30 options)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scaling-seeds", type=int, default=2, help="seeds of the scaling sweeps")
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--skip-full", action="store_true", help="only the scaling sweeps")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average {os.getloadavg()}")
    if not args.skip_full:
        sweep(f"full sweep, pool ×{args.workers}", LocalPool(args.workers), args.seeds)
    s = args.scaling_seeds
    one = sweep("scaling, pool ×1", LocalPool(1), s)
    two = sweep("scaling, pool ×2", LocalPool(2), s)
    print(f"speed-up 1 → 2 workers: {one['wall_s'] / two['wall_s']:.2f}×")
    if args.no_ray:
        return
    for k, v in RAY_ENV.items():  # read when Ray is imported
        os.environ[k] = v
    try:
        import ray  # noqa: F401
    except ModuleNotFoundError:
        print('Ray not installed (pip install "drilltwin[cluster]"): no Ray figures')
        return
    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
    head = ray_head(port)
    try:
        rr = sweep("scaling, Ray head (2 CPUs)", RayExecutor(f"127.0.0.1:{port}"), s)
        print(f"Ray against the pool (×2): {rr['wall_s'] / two['wall_s']:.2f}× the wall time")
    finally:
        head.terminate()
        try:
            head.wait(timeout=45)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, 9)


if __name__ == "__main__":
    main()
