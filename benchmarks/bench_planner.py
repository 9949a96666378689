"""Speed of `drilltwin plan`: a 300-run sweep (5 bent angles × 3 path methods × 2 controllers ×
10 seeds on S3 with full noise, plus the 5 floor solves) on the local pool; the scaling from 1 to
2 workers and the local pool against a local Ray head, on a smaller sweep.

    python benchmarks/bench_planner.py [--seeds 10] [--workers 2] [--scaling-seeds 2] [--no-ray]
        [--dir DIR] [--only full|pool1|pool2|ray ...]

Every sweep starts from an empty cache (each run is computed). Prints the wall time, runs per
second and runs per second per worker, the median wall time of one run inside a worker, and the
machine's load average (the machine may be shared: read the figures with it). The aim for the
300-run sweep on two cores is ≤ 2 minutes.

Partial figures: every sweep prints its progress (runs computed, wall time so far, runs/s) every
`--every` runs, and on Ctrl-C the figures so far. With `--dir DIR` each sweep keeps its cache and
a ledger (runs computed, wall time spent computing them, load averages seen) in DIR/<sweep>: run
again with the same DIR and a sweep computes only what is missing, adding its wall time to the
ledger, so a sweep stopped part way can be finished later and its figures are the sums over the
sittings (say so when quoting them: the load may differ between sittings).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.planner.executors import LocalPool, RayExecutor  # noqa: E402
from server.planner.local_ray import RAY_ENV, LocalRayHead  # noqa: E402
from server.planner.planner import Planner  # noqa: E402
from server.planner.request import parse_request  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402

SWEEPS = ("full", "pool1", "pool2", "ray")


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


class Ledger:
    """What a sweep has computed over its sittings: runs, floors, wall time, load averages."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        data = {}
        if path is not None and path.exists():
            data = json.loads(path.read_text())
        self.runs = int(data.get("runs", 0))
        self.floors = int(data.get("floors", 0))
        self.wall_s = float(data.get("wall_s", 0.0))
        self.loads = list(data.get("loads", []))
        self.sittings = int(data.get("sittings", 0))

    def save(self) -> None:
        if self.path is None:
            return
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(
            json.dumps(
                {
                    "runs": self.runs,
                    "floors": self.floors,
                    "wall_s": self.wall_s,
                    "loads": self.loads,
                    "sittings": self.sittings,
                }
            )
        )
        os.replace(tmp, self.path)


def line(label: str, led: Ledger, workers: int, total: int, extra: str = "") -> str:
    rate = led.runs / led.wall_s if led.wall_s > 0 else 0.0
    loads = f"{min(led.loads):.1f}–{max(led.loads):.1f}" if led.loads else "?"
    return (
        f"{label:<28} {led.runs:>4}/{total} runs (+{led.floors} floors)  {workers} workers  "
        f"wall {led.wall_s:7.1f} s  {rate:.3f} runs/s ({rate / workers:.3f} per worker)  "
        f"load {loads}  sittings {led.sittings}{extra}"
    )


def sweep(label: str, slug: str, executor, seeds: int, keep: Path | None, every: int) -> dict:
    """One sweep; the figures count only the runs computed (by this or earlier sittings)."""
    settings = parse_request(request(seeds))
    total = settings.max_runs
    tmp = None
    if keep is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name)
    else:
        out = keep / slug
        out.mkdir(parents=True, exist_ok=True)
    led = Ledger(None if keep is None else out / "ledger.json")
    led.sittings += 1
    led.loads.append(round(os.getloadavg()[0], 2))
    base_wall = led.wall_s
    done_before = led.runs + led.floors
    t0 = time.perf_counter()
    last_print = [led.runs]

    def progress(done: int, _total: int, what: str) -> None:
        if what.endswith("(cached)"):
            return
        if what.startswith("floor"):
            led.floors += 1
        else:
            led.runs += 1
        led.wall_s = base_wall + time.perf_counter() - t0
        if led.runs % 10 == 0:
            led.loads.append(round(os.getloadavg()[0], 2))
        led.save()
        if led.runs - last_print[0] >= every:
            last_print[0] = led.runs
            print("  … " + line(label, led, executor.workers, total), flush=True)

    p = Planner(settings, executor, out, progress=progress)
    try:
        doc = p.run()
    except KeyboardInterrupt:
        led.wall_s = base_wall + time.perf_counter() - t0
        led.save()
        print("interrupted: " + line(label, led, executor.workers, total), flush=True)
        raise
    finally:
        executor.close()
        if tmp is not None:
            tmp.cleanup()
    if led.runs + led.floors > done_before:  # this sitting computed something: its time counts
        led.wall_s = base_wall + time.perf_counter() - t0
        led.loads.append(round(os.getloadavg()[0], 2))
    else:
        led.sittings -= 1
        led.loads.pop()
    led.save()
    per_run = statistics.median(r["wall_time_s"] for r in doc["runs"])
    best = doc["recommended"]["option"]["key"] if doc["recommended"] else None
    print(
        line(label, led, executor.workers, total, f"  one run {per_run:.2f} s  best {best}"),
        flush=True,
    )
    return {"wall_s": led.wall_s, "runs": led.runs, "workers": executor.workers}


def ratio(a: dict | None, b: dict | None) -> float | None:
    """a's wall time per computed run over b's."""
    if not a or not b or not a["runs"] or not b["runs"]:
        return None
    return (a["wall_s"] / a["runs"]) / (b["wall_s"] / b["runs"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10, help="seeds of the full sweep (30 options)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scaling-seeds", type=int, default=2, help="seeds of the scaling sweeps")
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--only", nargs="+", choices=SWEEPS, default=list(SWEEPS))
    ap.add_argument("--dir", type=Path, default=None, help="keep caches and ledgers (resumable)")
    ap.add_argument("--every", type=int, default=10, help="print progress every N runs")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average {os.getloadavg()}", flush=True)
    s = args.scaling_seeds
    res: dict[str, dict] = {}
    if "full" in args.only:
        res["full"] = sweep(
            f"full sweep, pool ×{args.workers}",
            f"full-{args.seeds}s-{args.workers}w",
            LocalPool(args.workers),
            args.seeds,
            args.dir,
            args.every,
        )
    if "pool1" in args.only:
        res["pool1"] = sweep("scaling, pool ×1", f"pool1-{s}s", LocalPool(1), s, args.dir, 10)
    if "pool2" in args.only:
        res["pool2"] = sweep("scaling, pool ×2", f"pool2-{s}s", LocalPool(2), s, args.dir, 10)
    r = ratio(res.get("pool1"), res.get("pool2"))
    if r is not None:
        print(f"speed-up 1 → 2 workers: {r:.2f}× (wall time per run, ×1 over ×2)")
    if args.no_ray or "ray" not in args.only:
        return
    for k, v in RAY_ENV.items():  # read when Ray is imported
        os.environ[k] = v
    try:
        import ray  # noqa: F401
    except ModuleNotFoundError:
        print('Ray not installed (pip install "drilltwin[cluster]"): no Ray figures')
        return
    head = LocalRayHead(cpus=2, env={"PYTHONPATH": str(ROOT)}).start()
    try:
        ex = RayExecutor(head.address)
        res["ray"] = sweep("scaling, Ray head (2 CPUs)", f"ray-{s}s", ex, s, args.dir, 10)
    finally:
        killed = head.stop()  # the head and every process it started (ray:: workers too)
        print(f"Ray head stopped ({len(killed)} leftover processes killed)", flush=True)
    r = ratio(res.get("ray"), res.get("pool2"))
    if r is not None:
        print(f"Ray against the pool (×2): {r:.2f}× the wall time per run")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        sys.exit(130)
