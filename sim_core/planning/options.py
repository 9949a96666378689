"""Planning options for competition day: the grid of (bent angle, path method, controller), the
scenario each option runs, the key of one run's configuration, and the ranking of options by
the scores of their closed-loop runs.

Pure: no files, processes or clocks. The planner (server/planner) runs the scenarios and hands
the run records back here.

A run record is a plain dict (see `run_record` in server/planner/runs.py): `score_m` (the
thesis score, Σ over the targets of the distance from the target to the closest point of the
true path, m; None when the run has no true path), `target_errors_m` (per target, m),
`finished`, `sim_time_s`, `fallbacks`, `safety_sequences`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

from sim_core.config import NoiseConfig, Scenario
from sim_core.units import INCH_M

#: Run-configuration schema: bump when what a run records changes, so old cached runs are not used.
RUN_SCHEMA = 1

PATH_METHODS = ("spline", "circle", "nmpc")
CONTROLLERS = ("pid", "mpc", "nmpc")
NOISE_LEVELS = ("realistic", "none")

#: Thesis §8.3.3 "realistic" sensor and process noise (the S3 noisy scenarios' values).
REALISTIC_NOISE = {
    "acc_bias": 0.05,
    "acc_noise": 0.01,
    "mag_bias": 0.05,
    "mag_noise": 0.01,
    "w_omega": 1.0e-8,
    "w_pos": 1.0e-8,
}

#: A target counts as hit when the hole passes within the bit's radius of it (1.5 in bit).
DEFAULT_TOLERANCE_M = 0.75 * INCH_M


@dataclass(frozen=True, order=True)
class Option:
    """One plan a team can drill: a bent sub, a reference-path method and a controller."""

    bent_angle_deg: float
    path: str
    controller: str

    @property
    def key(self) -> str:
        """A stable, readable name: "5.1deg-spline-pid"."""
        return f"{self.bent_angle_deg:g}deg-{self.path}-{self.controller}"

    def as_dict(self) -> dict:
        return {
            "key": self.key,
            "bent_angle_deg": self.bent_angle_deg,
            "path": self.path,
            "controller": self.controller,
        }


def option_grid(
    bent_angles_deg: list[float], paths: list[str], controllers: list[str]
) -> list[Option]:
    """Every combination, in a fixed order (bent angle, path, controller)."""
    return [
        Option(float(a), p, c)
        for a in sorted(set(float(a) for a in bent_angles_deg))
        for p in dict.fromkeys(paths)
        for c in dict.fromkeys(controllers)
    ]


def noise_config(level: str, base: NoiseConfig) -> NoiseConfig:
    """The base scenario's noise set to `level`: "realistic" (thesis §8.3.3) or "none" (all 0)."""
    if level == "realistic":
        return base.model_copy(update=REALISTIC_NOISE)
    if level == "none":
        return NoiseConfig(imu_mode=base.imu_mode)
    raise ValueError(f"unknown noise level {level!r}; allowed: {', '.join(NOISE_LEVELS)}")


def option_scenario(base: Scenario, option: Option, noise: str | None = None) -> Scenario:
    """The scenario that drills `option` from `base` (noise level applied unless None).

    The circle path keeps the option's bent angle (the option names the BHA), and the option's
    bent angle is put among the BHAs on the rig floor.
    """
    available = sorted(set(base.bha.bent_angles_available_deg) | {option.bent_angle_deg})
    bha = base.bha.model_copy(
        update={"bent_angle_deg": option.bent_angle_deg, "bent_angles_available_deg": available}
    )
    path = base.path.model_copy(update={"method": option.path, "set_bent_angle_from_circle": False})
    controller = base.controller.model_copy(update={"kind": option.controller})
    update: dict = {"bha": bha, "path": path, "controller": controller}
    if noise is not None:
        update["noise"] = noise_config(noise, base.noise)
    sc = base.model_copy(update=update)
    # a validated copy (model_copy does not validate): the same checks a scenario file gets
    return Scenario.model_validate(sc.model_dump())


def run_config(scenario: Scenario, seed: int) -> dict:
    """What defines one run's result: the scenario without its name and description, the seed."""
    data = scenario.model_dump(mode="json", exclude={"name", "description", "seed"})
    return {"schema": RUN_SCHEMA, "seed": int(seed), "scenario": data}


def run_key(scenario: Scenario, seed: int) -> str:
    """SHA-256 of the canonical JSON of `run_config` (hex, 64 characters)."""
    text = json.dumps(run_config(scenario, seed), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


# ----------------------------------------------------------------------------- ranking
def _score(rec: dict) -> float:
    """A run's summed miss for ranking: a run that did not finish counts as an infinite miss."""
    s = rec.get("score_m")
    return float(s) if rec.get("finished") and s is not None else math.inf


_INF_STANDIN = 1e9  # m: stands for a run that did not finish inside percentile interpolation


def _finite_or_none(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


def option_stats(records: list[dict], n_targets: int, tolerances_m: list[float]) -> dict:
    """Figures of one option over its runs (the records of distinct seeds).

    Scores in m: median, p90 (linear interpolation), worst; per target the median miss and the
    share of runs whose miss is within that target's tolerance; median simulated time to finish
    (s); total solver fallbacks and safety sequences; runs that did not finish.
    """
    if not records:
        return {"runs": 0}
    scores = np.array([_score(r) for r in records])
    errs = np.array(
        [
            r.get("target_errors_m") or [math.inf] * n_targets
            if r.get("finished")
            else [math.inf] * n_targets
            for r in records
        ],
        dtype=float,
    )
    tol = np.asarray(tolerances_m, dtype=float)
    big = np.where(np.isfinite(scores), scores, _INF_STANDIN)  # percentiles without inf − inf
    p90 = float(np.percentile(big, 90))
    times = [r["sim_time_s"] for r in records if r.get("finished")]
    return {
        "runs": len(records),
        "seeds": sorted(int(r["seed"]) for r in records),
        "median_m": _finite_or_none(float(np.median(scores))),
        "p90_m": None if p90 >= _INF_STANDIN / 10 else p90,
        "worst_m": _finite_or_none(float(np.max(scores))),
        "target_median_m": [_finite_or_none(float(v)) for v in np.median(errs, axis=0)],
        "target_within_tolerance": [float(v) for v in np.mean(errs <= tol, axis=0)],
        "time_to_finish_s": float(np.median(times)) if times else None,
        "unfinished": int(sum(1 for r in records if not r.get("finished"))),
        "fallbacks": int(sum(int(r.get("fallbacks", 0)) for r in records)),
        "safety_sequences": int(sum(int(r.get("safety_sequences", 0)) for r in records)),
    }


def rank_key(stats: dict, option: Option) -> tuple:
    """Sort key, best first: median, then p90, then worst (None = infinite), then the option."""

    def val(k: str) -> float:
        v = stats.get(k)
        return math.inf if v is None else float(v)

    return (val("median_m"), val("p90_m"), val("worst_m"), option)


def rank_options(
    records: dict[Option, list[dict]],
    n_targets: int,
    tolerances_m: list[float],
    seeds: list[int] | None = None,
) -> list[tuple[Option, dict]]:
    """[(option, stats)] best first; only the runs of `seeds` count when given (so every option
    is compared on the same seeds). The order depends on the records alone."""
    out = []
    for opt, recs in records.items():
        use = [r for r in recs if seeds is None or int(r["seed"]) in seeds]
        use = sorted(use, key=lambda r: int(r["seed"]))
        out.append((opt, option_stats(use, n_targets, tolerances_m)))
    return sorted(out, key=lambda t: rank_key(t[1], t[0]))
