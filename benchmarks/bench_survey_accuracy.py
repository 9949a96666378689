"""Accuracy with and without survey mode: S3 with full noise and bias, directional PID.

Prints, for surveys off (the thesis's operation) and on (every 2.5 cm of MD, the Drillbotics
survey interval), the median, min and max of score_actual over seeds 0–9, the run's simulated
and wall time, and the surveys' own figures: stations taken and the distance from the survey's
projection to the bit at total depth to the true bit. `--update` adds a third row with the
stations used as EKF position updates.

    python benchmarks/bench_survey_accuracy.py [--seeds 10] [--jobs 4] [--update]

The bar (SPEC §12, thesis §8.4.2): median score_actual ≤ 0.0587 m (thesis PID + spline).
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, load_scenario
from sim_core.twin import Twin

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "s3-competition-noisy.yaml"
THESIS_PID_SPLINE_M = 0.0587


def run_one(args: tuple[float | None, bool, int]) -> dict:
    interval, update, seed = args
    sc = load_scenario(SCENARIO)
    op = sc.operation.model_copy(
        update={"survey_interval_m": interval, "survey_update_estimator": update}
    )
    sc = sc.model_copy(update={"operation": op})
    t0 = time.perf_counter()
    s = Twin(sc, seed=seed).run(headless=True).summary
    s["wall"] = time.perf_counter() - t0
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=1, help="local processes")
    ap.add_argument("--update", action="store_true", help="also: stations as EKF updates")
    a = ap.parse_args()
    configs = [
        ("surveys off", None, False),
        ("surveys every 2.5 cm", DEFAULT_SURVEY_INTERVAL_M, False),
    ]
    if a.update:
        configs.append(("surveys + EKF update", DEFAULT_SURVEY_INTERVAL_M, True))
    jobs = [(iv, up, seed) for _, iv, up in configs for seed in range(a.seeds)]
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        results = list(ex.map(run_one, jobs))
    print(
        f"S3 noisy, directional PID, seeds 0–{a.seeds - 1}; bar: median ≤ {THESIS_PID_SPLINE_M} m"
    )
    print(
        f"{'':22} {'median':>8} {'min':>8} {'max':>8} {'finished':>9} {'sim s':>7} "
        f"{'wall s':>7} {'stations':>9} {'survey bit err':>15}"
    )
    for k, (label, _, _) in enumerate(configs):
        rs = results[k * a.seeds : (k + 1) * a.seeds]
        sa = [r["score_actual"] for r in rs]
        fin = sum(bool(r["finished"]) for r in rs)
        errs = [r["survey"]["bit_error_actual_m"] for r in rs if r["survey"]["bit_error_actual_m"]]
        err = f"{statistics.median(errs):.4f} m (med)" if errs else "–"
        st = statistics.median([r["survey"]["stations"] for r in rs])
        print(
            f"{label:22} {statistics.median(sa):8.4f} {min(sa):8.4f} {max(sa):8.4f} "
            f"{fin:>6}/{len(rs):<2} {statistics.mean(r['sim_time_s'] for r in rs):7.0f} "
            f"{statistics.mean(r['wall'] for r in rs):7.2f} {st:9.0f} {err:>15}"
        )
        print("  per seed: " + " ".join(f"{v:.4f}" for v in sa))


if __name__ == "__main__":
    main()
