"""The thesis's results table (§8.4.2, SPEC §12) side by side with ours: S3 with full noise and
bias, {PID, MPC, NMPC} × {spline, NMPC path}; median and spread (min–max) of the real and the
estimated score over N seeds, with the fallback count and the real-time factor.

    python benchmarks/bench_thesis_table.py [--seeds 10] [--workers 2]

Printed figures, not a test (the machine is shared and noisy; read the speeds as orders).
"""

from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
THESIS = {
    ("pid", "spline"): (0.0587, 0.0512),
    ("pid", "nmpc"): (0.0947, 0.107),
    ("mpc", "spline"): (0.0593, 0.0508),
    ("mpc", "nmpc"): (0.0471, 0.0519),
    ("nmpc", "spline"): (0.0557, 0.0492),
    ("nmpc", "nmpc"): (0.0411, 0.0524),
}


def one(args: tuple[str, str, int]) -> tuple[str, str, int, float, float, int, float]:
    from sim_core.config import load_scenario
    from sim_core.twin import Twin

    ctrl, path, seed = args
    sc = load_scenario(ROOT / "scenarios" / f"s3-noisy-{ctrl}-{path}.yaml")
    s = Twin(sc, seed=seed).run(headless=True).summary
    return (
        ctrl,
        path,
        seed,
        s["score_actual"],
        s["score_estimated"],
        s["fallbacks"],
        s["realtime_factor"] or 0.0,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    jobs = [(c, p, s) for (c, p) in THESIS for s in range(1, a.seeds + 1)]
    with ProcessPoolExecutor(a.workers) as ex:
        results = list(ex.map(one, jobs))
    print(f"S3 with full noise, {a.seeds} seeds (scores in m; ours: median [min–max])")
    print(
        f"{'controller + path':22s} {'thesis real':>11s} {'ours real':>24s} "
        f"{'thesis est':>10s} {'ours est':>24s} {'fallbacks':>9s} {'RTF':>5s}"
    )
    for (c, p), (ta, te) in THESIS.items():
        rows = [r for r in results if r[0] == c and r[1] == p]
        sa = [r[3] for r in rows]
        se = [r[4] for r in rows]
        fb = sum(r[5] for r in rows)
        rtf = statistics.median(r[6] for r in rows)
        print(
            f"{c.upper() + ' + ' + p:22s} {ta:11.4f} "
            f"{statistics.median(sa):8.4f} [{min(sa):.4f}–{max(sa):.4f}] {te:10.4f} "
            f"{statistics.median(se):8.4f} [{min(se):.4f}–{max(se):.4f}] {fb:9d} {rtf:5.0f}"
        )


if __name__ == "__main__":
    main()
