"""Speed of a full S3 run (PID + EKF, dt = 0.1 s): simulated seconds per CPU second of one
core, and the per-tick cost of each stage of the loop — the pure path (the plant's tick as
plain Python, the EKF its CasADi function, every Frame built), the compiled path (the numba
kernels of the plant's tick and the EKF, when numba is installed) and the compiled path headless
(`Twin.run(headless=True)`: no rig-floor guidance refresh, no shadow model, no Frames for ticks
without events; the same summary), side by side and measured in the same process, so the
ratios compare like with like on a shared machine.

    python benchmarks/bench_speed.py [--scenario scenarios/s3-competition-noisy.yaml] [--repeat 3]
                                     [--before <checkout of earlier code>]

`--before DIR` measures the code in DIR (e.g. `git worktree add /tmp/before 300530a`) with this
same script in a child process (`PYTHONPATH=DIR`), its compiled and headless columns printed
beside this code's; runs alternate between the two (before, after, before, …) so a change in
the machine's load reaches both alike. Without it the figures recorded before the loop's
per-tick work was cut (`BEFORE_RECORDED`) are printed for reference.

Times are the CPU time of the benchmark's thread (`time.thread_time`), which a loaded machine
inflates far less than wall time. Stages are timed by wrapping the twin's collaborators; the
wrappers add ~1 µs per call, so the stage sum is a little above the untimed tick cost.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

from sim_core.config import load_scenario
from sim_core.kernels import JIT_ENV, jit_available
from sim_core.record import RunRecorder
from sim_core.twin import Twin

ROOT = Path(__file__).resolve().parent.parent


clock_ns = time.thread_time_ns  # CPU time of this thread: a loaded machine does not inflate it

# Recorded at commit 300530a (before the loop's per-tick work was cut) on a quiet machine,
# `python benchmarks/bench_speed.py --repeat 1`, S3 noisy, seed 0, 7,857 ticks: the compiled path
# every Frame and headless, real-time factor and CPU µs a tick by stage.
BEFORE_RECORDED = {
    "commit": "300530a",
    "every Frame": {"rtf": 439.0, "us_tick": 228.0},
    "headless": {
        "rtf": 1119.0,
        "us_tick": 89.0,
        "stages": {
            "source (plant + sensors)": 20.6,
            "steering (reference, tool face)": 18.6,
            "navigation (bit, hole direction)": 14.9,
            "estimator (EKF)": 13.0,
            "loop glue (rest)": 12.1,
            "supervisor": 8.8,
            "directional controller": 5.9,
            "source truth (snapshot)": 2.1,
        },
    },
    "every Frame extra": {"rig-floor guidance": 33.5, "frame assembly": 26.1},
}


def timed(store, name, fn):
    def wrapper(*a, **k):
        t0 = clock_ns()
        try:
            return fn(*a, **k)
        finally:
            store[name] += clock_ns() - t0

    return wrapper


@contextmanager
def plant_path(fast: bool):
    """Twins made inside use the compiled plant kernel (fast) or the pure path."""
    old = os.environ.get(JIT_ENV)
    os.environ[JIT_ENV] = "1" if fast else "0"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(JIT_ENV, None)
        else:
            os.environ[JIT_ENV] = old


def whole_runs(
    sc, fast: bool, headless: bool, repeat: int, first_seed: int = 0
) -> tuple[list[float], int, float, str]:
    """Real-time factors of `repeat` whole runs (seeds first_seed…), ticks and simulated time of
    the last, and the plant kernel that ran."""
    rates, ticks, sim_t, kernel = [], 0, 0.0, ""
    for k in range(first_seed, first_seed + repeat):
        with plant_path(fast):
            tw = Twin(sc, seed=k)
        kernel = tw.source.plant.kernel
        t0 = time.thread_time()
        tw.run(headless=headless)
        rates.append(tw.t / (time.thread_time() - t0))
        ticks, sim_t = tw.tick, tw.t
    return rates, ticks, sim_t, kernel


def stage_table(sc, fast: bool, headless: bool) -> tuple[dict[str, float], float]:
    """Per-tick µs of each stage over one instrumented run (seed 0), and the instrumented total."""
    store: dict[str, int] = defaultdict(int)
    with plant_path(fast):
        tw = Twin(sc, seed=0)
    tw.source.step = timed(store, "source (plant + sensors)", tw.source.step)
    tw.source.truth = timed(store, "source truth (snapshot)", tw.source.truth)
    tw.estimator.step = timed(store, "estimator (EKF)", tw.estimator.step)
    tw.navigation.update = timed(store, "navigation (bit, hole direction)", tw.navigation.update)
    tw.steering.demand = timed(store, "steering (reference, tool face)", tw.steering.demand)
    tw.supervisor.step = timed(store, "supervisor", tw.supervisor.step)
    tw.simple.step = timed(store, "simple-operation PIDs", tw.simple.step)
    tw.directional.step = timed(store, "directional controller", tw.directional.step)
    tw.rig_floor.update = timed(store, "rig-floor guidance", tw.rig_floor.update)
    tw.rig_floor.passed = timed(store, "targets passed", tw.rig_floor.passed)
    tw._frame = timed(store, "frame assembly", tw._frame)
    if getattr(tw, "shadow", None) is not None:
        tw.shadow.step = timed(store, "shadow model", tw.shadow.step)
    record = RunRecorder(tw.info)
    n = 0
    t0 = clock_ns()
    while not tw.done:
        f, fix = tw._tick(headless)
        t1 = clock_ns()
        if f is None:
            record.add_positions(fix.bit_i, fix.true_bit_i)
        else:
            record.add(f)
        store["recording (RunRecorder)"] += clock_ns() - t1
        n += 1
    total = clock_ns() - t0
    out = {k: v / n / 1e3 for k, v in store.items()}
    out["loop glue (rest)"] = (total - sum(store.values())) / n / 1e3
    return out, total / n / 1e3


def plant_figures(sc) -> None:
    """CPU µs of the plant's Euler step and of a whole plant tick, pure path against the
    compiled kernel (same process, medians of 3 × 4,000 calls while drilling on bottom)."""
    import numpy as np

    from sim_core import kernels
    from sim_core.model import ModelParams, derivative
    from sim_core.plant import Command, Plant

    p = ModelParams.from_scenario(sc)
    plants = {"pure": Plant(sc, np.random.default_rng(0), p, fast=False)}
    kern = kernels.euler_kernel()
    if kern is not None:
        plants["compiled"] = Plant(sc, np.random.default_rng(0), p)
    cmd = Command(5.0, 0.7, True)
    for q in plants.values():
        for _ in range(400):  # tag rock, drill on bottom
            q.step(cmd)
    x, th = plants["pure"].x.copy(), kernels.param_vector(p)
    u, rd, out = np.array([5.0, 0.7]), np.array([1e-3, sc.dt_s]), np.empty(7)

    def cpu_us(f, n=4000):
        t0 = time.thread_time()
        for _ in range(n):
            f()
        return (time.thread_time() - t0) / n * 1e6

    rows: dict[str, list[float]] = defaultdict(list)
    for _ in range(3):
        rows["Euler step, model.derivative"].append(
            cpu_us(lambda: x + sc.dt_s * derivative(x, (5.0, 0.7), p, 1e-3))
        )
        if kern is not None:
            rows["Euler step, compiled kernel"].append(cpu_us(lambda: kern(x, u, rd, th, out)))
        for name, q in plants.items():
            rows[f"plant tick, {name}"].append(cpu_us(lambda q=q: q.step(cmd)))
    print("\nplant (CPU µs, medians):")
    for name, v in rows.items():
        print(f"  {name:<32}{statistics.median(v):8.1f}")


def measure(
    sc, repeat: int, paths: list[tuple[str, bool, bool]], first_seed: int = 0, stages: bool = True
) -> dict:
    """Whole runs (seeds first_seed…) and the stage table (seed 0) of each (label, compiled,
    headless) path."""
    if any(fast for _, fast, _ in paths):
        with plant_path(True):
            Twin(sc, seed=0).run(headless=True)  # compile (or load) the kernels before timing
    out = {}
    for label, fast, headless in paths:
        rates, ticks, sim_t, kernel = whole_runs(sc, fast, headless, repeat, first_seed)
        table, total = stage_table(sc, fast, headless) if stages else ({}, 0.0)
        out[label] = {
            "rates": rates,
            "ticks": ticks,
            "sim_t": sim_t,
            "kernel": kernel,
            "stages": table,
            "total": total,
        }
    return out


def measure_before(checkout: str, scenario: str, seed: int, stages: bool) -> dict:
    """This script's compiled and headless columns for the code in `checkout` (a child
    process importing it): one run of `seed` each, and the stage table if `stages`."""
    env = {**os.environ, "PYTHONPATH": checkout}
    cmd = [sys.executable, __file__, "--scenario", scenario, "--json", "--first-seed", str(seed)]
    cmd += [] if stages else ["--no-stages"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def print_table(columns: dict[str, dict], repeat: int) -> None:
    first = next(iter(columns.values()))
    ticks, sim_t = first["ticks"], first["sim_t"]
    print(f"{ticks} ticks, {sim_t:.0f} s simulated (seeds 0–{repeat - 1})")
    w = max(12, *(len(k) + 2 for k in columns))
    print(f"{'':34s}" + "".join(f"{label:>{w}s}" for label in columns))
    print(f"{'plant kernel':34s}" + "".join(f"{c['kernel']:>{w}s}" for c in columns.values()))
    med = {label: statistics.median(c["rates"]) for label, c in columns.items()}
    print(f"{'real-time factor (median)':34s}" + "".join(f"{med[k]:>{w - 1}.0f}×" for k in columns))
    print(
        f"{'  runs':34s}"
        + "".join(f"{', '.join(f'{r:.0f}' for r in c['rates']):>{w}s}" for c in columns.values())
    )
    print(
        f"{'cost per tick (µs, uninstrumented)':34s}"
        + "".join(f"{1e6 * c['sim_t'] / med[k] / c['ticks']:>{w}.1f}" for k, c in columns.items())
    )
    print("\nper-tick cost by stage (µs, one instrumented run, seed 0):")
    names = sorted(first["stages"], key=lambda k: -first["stages"][k])
    for name in names:
        print(
            f"  {name:<32}"
            + "".join(f"{c['stages'].get(name, 0.0):>{w}.1f}" for c in columns.values())
        )
    print(
        f"  {'instrumented total':<32}" + "".join(f"{c['total']:>{w}.1f}" for c in columns.values())
    )


def print_recorded() -> None:
    r = BEFORE_RECORDED
    h = r["headless"]
    print(f"\nrecorded before (commit {r['commit']}, a quiet machine, --repeat 1, seed 0):")
    print(
        f"  every Frame {r['every Frame']['rtf']:.0f}× ({r['every Frame']['us_tick']:.0f} µs a tick), "
        f"headless {h['rtf']:.0f}× ({h['us_tick']:.0f} µs a tick)"
    )
    print("  headless per-tick cost by stage (µs):")
    for name, v in h["stages"].items():
        print(f"    {name:<32}{v:8.1f}")
    for name, v in r["every Frame extra"].items():
        print(f"    {name + ' (every Frame)':<32}{v:8.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/s3-competition-noisy.yaml"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--before", help="a checkout of earlier code to measure beside this one")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # --before's child
    ap.add_argument("--first-seed", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--no-stages", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    if args.json:  # the child of --before: one run of each compiled column
        paths = [("compiled", True, False), ("compiled, headless", True, True)]
        print(json.dumps(measure(sc, 1, paths, args.first_seed, not args.no_stages)))
        return
    # (label, compiled kernels, headless)
    if jit_available():
        paths = [("pure path", False, False), ("compiled", True, False)]
        paths += [("compiled, headless", True, True)]
    else:
        print("numba is not installed (extra 'fast'): the pure path only")
        paths = [("pure path", False, False), ("pure path, headless", False, True)]
    print(f"scenario {sc.name}")
    if not args.before:
        now = measure(sc, args.repeat, paths)
        print_table(now, args.repeat)
        print_recorded()
    else:
        before: dict = {}
        now = {}
        for k in range(args.repeat):  # alternate: before, after, before, after, …
            b = measure_before(args.before, args.scenario, k, stages=k == 0)
            a = measure(sc, 1, paths, first_seed=k, stages=k == 0)
            for store, part in ((before, b), (now, a)):
                for label, col in part.items():
                    if label not in store:
                        store[label] = col
                    else:
                        store[label]["rates"] += col["rates"]
        cols = {"pure path": now["pure path"]} if "pure path" in now else {}
        for label in ("compiled", "compiled, headless"):
            if label in before:
                cols[f"before: {label}"] = before[label]
            if label in now:
                cols[label] = now[label]
        print_table(cols, args.repeat)
        for label in ("compiled", "compiled, headless"):
            if label in before and label in now:
                r = statistics.median(now[label]["rates"]) / statistics.median(
                    before[label]["rates"]
                )
                print(f"{label}: after/before real-time factor {r:.2f}× (alternating runs)")
    plant_figures(sc)


if __name__ == "__main__":
    main()
