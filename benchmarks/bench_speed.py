"""Speed of a full S3 run (PID + EKF, dt = 0.1 s): simulated seconds per CPU second of one
core, and the per-tick cost of each stage of the loop — before (the pure path: the plant calls
`model.derivative`, the EKF its CasADi function, every Frame built), after (the compiled
kernels of the plant and the EKF, when numba is installed) and after headless
(`Twin.run(headless=True)`: no rig-floor guidance refresh, no Frames for ticks without events;
the same summary), side by side and measured in the same process, so the ratios compare like
with like on a shared machine.

    python benchmarks/bench_speed.py [--scenario scenarios/s3-competition-noisy.yaml] [--repeat 3]

Times are the CPU time of the benchmark's thread (`time.thread_time`), which a loaded machine
inflates far less than wall time. Stages are timed by wrapping the twin's collaborators; the
wrappers add ~1 µs per call, so the stage sum is a little above the untimed tick cost. The
figures of an earlier version of the code come from running this script against its checkout
(`PYTHONPATH=<checkout> python benchmarks/bench_speed.py`).
"""

from __future__ import annotations

import argparse
import os
import statistics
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


def whole_runs(sc, fast: bool, headless: bool, repeat: int) -> tuple[list[float], int, float, str]:
    """Real-time factors of `repeat` whole runs (seeds 0…), ticks and simulated time of the last,
    and the plant kernel that ran."""
    rates, ticks, sim_t, kernel = [], 0, 0.0, ""
    for k in range(repeat):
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/s3-competition-noisy.yaml"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    # (label, compiled plant kernel, headless)
    paths = [("before", False, False)]
    if jit_available():
        paths += [("after", True, False), ("after, headless", True, True)]
    else:
        print("numba is not installed (extra 'fast'): the plant's pure path only")
        paths += [("headless", False, True)]
    if jit_available():
        with plant_path(True):
            Twin(sc, seed=0)  # compile (or load) the kernel before timing
    runs, tables = {}, {}
    for label, fast, headless in paths:
        runs[label] = whole_runs(sc, fast, headless, args.repeat)
    for label, fast, headless in paths:
        tables[label] = stage_table(sc, fast, headless)
    _, ticks, sim_t, _ = runs["before"]
    print(f"scenario {sc.name}: {ticks} ticks, {sim_t:.0f} s simulated (seeds 0–{args.repeat - 1})")
    print(f"{'':34s}" + "".join(f"{label:>22s}" for label, *_ in paths))
    print(f"{'plant kernel':34s}" + "".join(f"{runs[label][3]:>22s}" for label, *_ in paths))
    med = {label: statistics.median(runs[label][0]) for label, *_ in paths}
    print(
        f"{'real-time factor (median)':34s}"
        + "".join(f"{med[label]:>21.0f}×" for label, *_ in paths)
    )
    print(
        f"{'  runs':34s}"
        + "".join(f"{', '.join(f'{r:.0f}' for r in runs[label][0]):>22s}" for label, *_ in paths)
    )
    print(
        f"{'cost per tick (µs, uninstrumented)':34s}"
        + "".join(f"{1e6 * sim_t / med[label] / ticks:>22.1f}" for label, *_ in paths)
    )
    print("\nper-tick cost by stage (µs, one instrumented run, seed 0):")
    names = sorted(tables["before"][0], key=lambda k: -tables["before"][0][k])
    for name in names:
        print(
            f"  {name:<32}"
            + "".join(f"{tables[label][0].get(name, 0.0):>22.1f}" for label, *_ in paths)
        )
    print(
        f"  {'instrumented total':<32}"
        + "".join(f"{tables[label][1]:>22.1f}" for label, *_ in paths)
    )
    for label, *_ in paths[1:]:
        print(f"{label}/before real-time factor: {med[label] / med['before']:.2f}× (same run)")
    plant_figures(sc)


if __name__ == "__main__":
    main()
