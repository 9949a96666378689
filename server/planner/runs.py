"""The unit of work of a plan: one closed-loop run or one floor solve, as plain data in and out.

A task is a dict that pickles cheaply and means the same on any machine:
    {"kind": "run", "key": <run hash>, "option": <key>, "seed": s, "scenario": <scenario dict>}
    {"kind": "floor", "key": <hash>, "bent_angle_deg": a, "scenario": <scenario dict>}
`run_task(task)` returns the record (JSON-ready). A run reads only the run's summary and its
paths (`Twin(scenario, seed=s).run(headless=True)`: the same summary without the per-tick
work nobody reads), never the twin's parts.
"""

from __future__ import annotations

import hashlib
import json
import signal

import numpy as np

from sim_core.config import Scenario
from sim_core.planning.floor import floor_solve
from sim_core.planning.options import RUN_SCHEMA, Option, option_scenario, run_key
from sim_core.record import RunResult
from sim_core.twin import Twin

PATH_POINTS = 120  # points kept of each path for the plots (every ~7 mm of an S3 well)


def thin_path(points_i: np.ndarray, n: int = PATH_POINTS) -> list[list[float]]:
    """About `n` points of a polyline (first and last kept), rounded to 0.1 mm, as lists."""
    p = np.asarray(points_i, dtype=float).reshape(-1, 3)
    if len(p) == 0:
        return []
    idx = np.unique(np.linspace(0, len(p) - 1, min(n, len(p))).round().astype(int))
    return np.round(p[idx], 4).tolist()


def run_record(result: RunResult) -> dict:
    """What a plan keeps of one run: the summary's scores and counts, the thinned paths."""
    s = result.summary
    return {
        "score_m": s["score_actual"],
        "score_estimated_m": s["score_estimated"],
        "target_errors_m": list(s["target_errors_actual"]),
        "horizontal_miss_m": list(s["horizontal_miss_at_tvd_actual"]),
        "finished": bool(s["finished"]),
        "final_mode": s["final_mode"],
        "sim_time_s": float(s["sim_time_s"]),
        "wall_time_s": float(s["wall_time_s"]),
        "fallbacks": int(s["fallbacks"]),
        "safety_sequences": int(s["safety_sequences"]),
        "bent_angle_deg": float(s["bent_angle_deg"]),
        "true_path_i": thin_path(result.true_path_i),
        "ref_path_i": thin_path(result.path.points_i),
    }


def run_task_for(option: Option, scenario: Scenario, seed: int) -> dict:
    """The task of one closed-loop run of `option` (its `scenario`, built by option_scenario)."""
    return {
        "kind": "run",
        "key": run_key(scenario, seed),
        "option": option.key,
        "seed": int(seed),
        "scenario": scenario.model_dump(mode="json"),
    }


def floor_task_for(base: Scenario, bent_angle_deg: float) -> dict:
    """The task of the floor solve of `bent_angle_deg` for the base scenario's targets."""
    what = {
        "schema": RUN_SCHEMA,
        "floor": float(bent_angle_deg),
        "targets": base.targets,
        "bha": base.bha.model_dump(mode="json", exclude={"bent_angle_deg"}),
        "pilot_depth_m": base.operation.pilot_depth_m,
    }
    key = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()
    return {
        "kind": "floor",
        "key": key,
        "bent_angle_deg": float(bent_angle_deg),
        "scenario": base.model_dump(mode="json"),
    }


def run_task(task: dict) -> dict:
    """Do one task (see the module doc); returns its record with the task's key."""
    sc = Scenario.model_validate(task["scenario"])
    if task["kind"] == "floor":
        res = floor_solve(sc, task["bent_angle_deg"])
        rec = res.as_dict() | {"path_i": thin_path(res.path_i)}
    else:
        result = Twin(sc, seed=task["seed"]).run(headless=True)
        rec = run_record(result) | {"option": task["option"], "seed": task["seed"]}
    return rec | {"kind": task["kind"], "key": task["key"]}


def ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C goes to the planner, which stops the workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


__all__ = ["floor_task_for", "ignore_sigint", "option_scenario", "run_task", "run_task_for"]
