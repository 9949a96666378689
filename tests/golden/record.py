"""Record the golden runs: `python -m tests.golden.record` rewrites tests/golden/*.json.

A golden is a run's summary (scores, per-target misses, transitions, survey counts) and a
fingerprint of its Frames (sums of the estimated and true bit positions, the WOB and the
commands over every tick). Record them only when a change is *meant* to change results, and
say why in the commit; a refactor must leave them equal (tests/test_golden.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

# (scenario file, seed): one PID, one NMPC, one with surveys, one with a jam
GOLDEN_RUNS = [
    ("s3-competition-noisy", 2),
    ("s3-noisy-nmpc-spline", 1),
    ("s3-competition-surveys", 3),
    ("s3-jam", 1),
]

SUMMARY_KEYS = (
    "finished",
    "final_mode",
    "score_actual",
    "score_estimated",
    "target_errors_actual",
    "target_errors_estimated",
    "horizontal_miss_at_tvd_actual",
    "sim_time_s",
    "safety_sequences",
    "fallbacks",
    "bent_angle_deg",
)


def _num(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


FINGERPRINT_COLUMNS = {
    # fingerprint key: time-series column
    "est_x_sum": "est_pos_i_x",
    "est_y_sum": "est_pos_i_y",
    "est_z_sum": "est_pos_i_z",
    "true_x_sum": "truth_pos_i_x",
    "true_y_sum": "truth_pos_i_y",
    "true_z_sum": "truth_pos_i_z",
    "wob_sum": "wob_n",
    "cmd_td_sum": "cmd_td_rpm",
    "cmd_hm_sum": "cmd_hm_rpm",
    "est_md_sum": "est_md_m",
}


def fingerprint(rows: list[dict]) -> dict:
    """Sums over every tick of a few columns that any change in the loop would move (the
    columns' names follow the time series'; the sums do not depend on them)."""
    out: dict = {"n_frames": len(rows)}
    for key, col in FINGERPRINT_COLUMNS.items():
        out[key] = float(sum(r[col] for r in rows))
    return out


def golden_run(name: str, seed: int, nmpc_kernel: str = "pure") -> dict:
    """Run one scenario and return its golden record. The NMPC takes its pure path unless
    `nmpc_kernel` says "auto": the goldens are the pure path's; the compiled path is held to
    them within the tolerance of tests/golden/test_golden.py."""
    from sim_core.config import load_scenario
    from sim_core.twin import Twin

    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    mpc = sc.controller.mpc.model_copy(update={"nmpc_kernel": nmpc_kernel})
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"mpc": mpc})})
    result = Twin(sc, seed=seed).run()
    s = result.summary
    rec = {k: s[k] for k in SUMMARY_KEYS}
    rec["transitions"] = s["transitions"]
    rec["survey_stations"] = s["survey"]["stations"]
    rec["fingerprint"] = fingerprint(result.rows)
    rec["controller_kernel"] = s["controller_kernel"]
    return json.loads(json.dumps(rec, default=_num))


def main() -> None:
    for name, seed in GOLDEN_RUNS:
        rec = golden_run(name, seed)
        (HERE / f"{name}-seed{seed}.json").write_text(json.dumps(rec, indent=1) + "\n")
        print(name, seed, rec["score_actual"], len(rec["transitions"]))


if __name__ == "__main__":
    main()
