"""Estimator quality over seeds of S3 with full noise: consistency, calibration, bias, cost.

    python3 benchmarks/bench_estimation.py [--seeds 20] [--scenario s3-competition-noisy]

For the filter before the noise model (the thesis's hand tuning, accelerometer y/z bias states
only, hole direction from the bit's recent motion) and after (noise model from the scenario,
accelerometer x/y/z and roll bias states, hole direction from the attitude), prints:
- the average NEES of the final bit position (3 dof) and of the BHA inclination and azimuth
  (1 dof each) against the two-sided 95 % χ² band for that many runs;
- the calibration of the hit probabilities recorded as the bit passed each target's depth
  (scoring and user radius): reliability table, mean predicted against observed, Brier score
  against the base rate; the same for the forecasts made 10 cm (TVD) before each target;
- the median roll bias, end bit error and guidance differences (estimate against truth), and
  those differences over the guidance's own ± (1σ);
- the filter's cost per tick (both back ends).
Figures depend on the machine for the timing only.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim_core.config import load_scenario  # noqa: E402
from sim_core.consistency import nees_band, run_grades  # noqa: E402
from sim_core.hit_probability import brier_score, reliability_table  # noqa: E402
from sim_core.twin import Twin  # noqa: E402

BEFORE = {
    "tuning": "manual",
    "estimate_mag_bias": False,
    "hole_direction": "bit_motion",
}


def with_estimator(sc, **upd):
    return sc.model_copy(update={"estimator": sc.estimator.model_copy(update=upd)})


def forecasts_before_targets(frames, targets_i, lead_m=0.10) -> list[dict]:
    """The forecast hit of each target from the first Frame within `lead_m` TVD above it."""
    out, k = [], 0
    for f in frames:
        while k < len(targets_i) and f.est_pos_i[2] >= targets_i[k, 2] - lead_m:
            if k < len(f.hits) and not f.hits[k].at_depth:
                out.append(f.hits[k].as_dict())
            k += 1
    return out


def calibration(rows: list[tuple[float, bool]], label: str) -> None:
    if not rows:
        print(f"  {label}: no predictions")
        return
    p = np.array([r[0] for r in rows])
    o = np.array([float(r[1]) for r in rows])
    base = float(o.mean())
    print(
        f"  {label}: n={len(p)}  mean predicted {p.mean():.3f}  observed {base:.3f}  "
        f"Brier {brier_score(p, o):.4f}  (base rate {brier_score(np.full_like(p, base), o):.4f})"
    )
    for r in reliability_table(p, o, bins=5):
        if r["count"]:
            print(
                f"    [{r['low']:.1f}, {r['high']:.1f}): n={r['count']:3d}  "
                f"predicted {r['mean_predicted']:.3f}  observed {r['observed']:.3f}"
            )


def evaluate(sc, seeds) -> dict:
    grades, at_depth, ahead = [], [], []
    radii = (sc.hit.scoring_radius_m, sc.hit.user_radius_m)
    t0 = time.perf_counter()
    for seed in seeds:
        res = Twin(sc, seed=seed).run()
        g = run_grades(res.frames)
        miss = res.summary["target_errors_actual"]
        grades.append(g)
        for h in g["hits"]:
            at_depth.append((h, miss[h["index"]]))
        for h in forecasts_before_targets(res.frames, res.info.targets_i):
            ahead.append((h, miss[h["index"]]))
    wall = time.perf_counter() - t0
    return {"grades": grades, "at_depth": at_depth, "ahead": ahead, "radii": radii, "wall": wall}


def report(name: str, ev: dict) -> None:
    g = ev["grades"]
    n = len(g)
    print(f"\n== {name}: {n} seeds ({ev['wall']:.0f} s)")
    for key, dof in (("nees_pos", 3), ("nees_inc", 1), ("nees_az", 1)):
        lo, hi = nees_band(dof, n)
        m = float(np.mean([x[key] for x in g]))
        inside = "inside" if lo <= m <= hi else "OUTSIDE"
        print(f"  mean {key}: {m:.3f}  (95 % band [{lo:.2f}, {hi:.2f}], {inside})")
    print(f"  median |roll bias|: {statistics.median(abs(x['roll_bias_deg']) for x in g):.3f}°")
    print(f"  median end bit error: {1000 * statistics.median(x['end_error_m'] for x in g):.2f} mm")
    dls = [v for x in g for v in x["dls_diff_deg_m"]]
    tf = [v for x in g for v in x["tool_face_diff_deg"]]
    print(
        f"  guidance, estimate vs truth (next target > 10 cm): median |ΔDLS| "
        f"{statistics.median(dls):.2f} °/m, |Δ tool face| {statistics.median(tf):.2f}°"
    )
    z_dls = [v for x in g for v in x["dls_z"]]
    z_tf = [v for x in g for v in x["tool_face_z"]]
    if z_dls and z_tf:
        print(
            f"  the guidance's ±: median |Δ|/σ DLS {statistics.median(z_dls):.3f}, tool face "
            f"{statistics.median(z_tf):.3f} (honest: 0.674, the median of |N(0, 1)|)"
        )
    r_s, r_u = ev["radii"]
    for label, rows in (("at the target's depth", ev["at_depth"]), ("10 cm before", ev["ahead"])):
        calibration(
            [(h["probability"], m <= r_s) for h, m in rows], f"{label}, r = {1000 * r_s:.1f} mm"
        )
        calibration(
            [(h["probability_user"], m <= r_u) for h, m in rows],
            f"{label}, r = {1000 * r_u:.1f} mm",
        )


def filter_cost(sc, backend: str, ticks: int = 3000) -> float:
    """Median wall time of one EKF step (µs) over the first `ticks` ticks of a run."""
    tw = Twin(with_estimator(sc, backend=backend), seed=0)
    times = []
    step = tw.estimator.step

    def timed(*a, **k):
        t = time.perf_counter()
        out = step(*a, **k)
        times.append(time.perf_counter() - t)
        return out

    tw.estimator.step = timed
    for _ in range(ticks):
        tw.step()
    return 1e6 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenario", default="s3-competition-noisy")
    args = ap.parse_args()
    sc = load_scenario(ROOT / "scenarios" / f"{args.scenario}.yaml")
    seeds = range(args.seeds)
    report(
        "before (manual tuning, y/z bias states, hole direction from bit motion)",
        evaluate(with_estimator(sc, **BEFORE), seeds),
    )
    report(
        "after (noise model, x/y/z + roll bias states, hole direction from the attitude)",
        evaluate(sc, seeds),
    )
    print("\n== filter cost per tick (median)")
    for name, upd in (("before", BEFORE), ("after", {})):
        for backend in ("casadi", "filterpy"):
            us = filter_cost(with_estimator(sc, **upd), backend)
            print(f"  {name:6s} {backend:8s} {us:7.1f} µs")


if __name__ == "__main__":
    main()
