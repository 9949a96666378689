"""Accuracy of the simulation core: S1–S3, noise-free and with full noise and bias, directional
PID + spline; median and spread of score_actual (and score_estimated) over N seeds, printed next
to the thesis's figures (SPEC §12; the thesis reports one run per case and only S3 noisy).

    python benchmarks/bench_accuracy.py [--seeds 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = [
    ("s1-simple", None, 0.006),
    ("s1-simple-noisy", None, 0.006),
    ("s2-azimuth", None, 0.008),
    ("s2-azimuth-noisy", None, 0.008),
    ("s3-competition", None, 0.025),
    ("s3-competition-noisy", (0.0587, 0.0512), 0.025),
]


def one(args: tuple[str, int]) -> tuple[str, int, float, float, bool]:
    from sim_core.config import load_scenario
    from sim_core.twin import Twin

    name, seed = args
    s = (
        Twin(load_scenario(ROOT / "scenarios" / f"{name}.yaml"), seed=seed)
        .run(headless=True)
        .summary
    )
    return name, seed, s["score_actual"], s["score_estimated"], s["finished"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    jobs = [(name, seed) for name, _, _ in CASES for seed in range(a.seeds)]
    with ProcessPoolExecutor(a.workers) as ex:
        results = list(ex.map(one, jobs))
    print(f"PID + spline, {a.seeds} seeds per case; scores are sums of target misses in metres")
    print(
        f"{'case':<22}{'actual median [min, max]':<30}{'estimated median':<18}{'thesis a / e':<16}floor"
    )
    for name, thesis, floor in CASES:
        rs = [r for r in results if r[0] == name]
        sa = [r[2] for r in rs]
        se = [r[3] for r in rs]
        fin = sum(r[4] for r in rs)
        th = f"{thesis[0]:.4f} / {thesis[1]:.4f}" if thesis else "—"
        print(
            f"{name:<22}{statistics.median(sa):.4f} [{min(sa):.4f}, {max(sa):.4f}]"
            f"{'':<6}{statistics.median(se):<18.4f}{th:<16}≈{floor:.3f}"
            + ("" if fin == len(rs) else f"  ({len(rs) - fin} runs did not finish)")
        )


if __name__ == "__main__":
    main()
