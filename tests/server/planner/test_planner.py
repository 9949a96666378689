"""`server/planner/planner.py`: the must-show results of the planner.

- On S3 with full noise the recommended option's confirmed median is no worse than the best of
  the six thesis-table scenarios (scenarios/s3-noisy-*.yaml) on the same seeds.
- On a target set the 5.1° BHA cannot reach but 6° can (checked with the floor solve), the plan
  recommends 6° and its median beats 5.1°'s.
- The cache makes a re-run skip every finished run and gives the same plan; the same request
  gives the same ranking.
"""

from __future__ import annotations

import json
import statistics

import pytest

from server.planner.cache import RunCache
from server.planner.executors import LocalPool
from server.planner.output import PLAN_CSV, RECOMMENDED
from server.planner.runs import run_task_for
from sim_core.config import load_scenario
from sim_core.planning.options import Option, run_key
from tests.server.planner.conftest import HARD_REQUEST, SCENARIOS, run_plan

THESIS = [
    "s3-noisy-pid-spline",
    "s3-noisy-mpc-spline",
    "s3-noisy-nmpc-spline",
    "s3-noisy-pid-nmpc",
    "s3-noisy-mpc-nmpc",
    "s3-noisy-nmpc-nmpc",
]
SEEDS = [1, 2, 3]


def _ranking_figures(doc: dict) -> list:
    return [
        (r["option"]["key"], r["stage"], r["runs"], r["median_m"], r["p90_m"], r["worst_m"])
        for r in doc["ranking"]
    ]


@pytest.mark.slow
def test_s3_recommendation_is_no_worse_than_the_best_thesis_combination(tmp_path):
    cache = RunCache(tmp_path / "cache")
    # the six thesis combinations on seeds 1–3 (their runs share the cache with the plan's
    # 5.1° PID options, which are the same configurations)
    tasks, owner = [], {}
    for name in THESIS:
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        for sd in SEEDS:
            t = run_task_for(Option(5.1, sc.path.method, sc.controller.kind), sc, sd)
            tasks.append(t)
            owner[t["key"]] = name
    pool = LocalPool(2)
    try:
        for rec in pool.imap(tasks):
            cache.put(rec["key"], rec)
    finally:
        pool.close()
    thesis = {}
    for name in THESIS:
        keys = [t["key"] for t in tasks if owner[t["key"]] == name]
        recs = [cache.get(k) for k in keys]
        assert all(r["finished"] for r in recs), name
        thesis[name] = statistics.median(r["score_m"] for r in recs)
    best_name = min(thesis, key=thesis.get)

    base = load_scenario(SCENARIOS / "s3-competition-noisy.yaml")
    req = {
        "scenario": base.model_dump(mode="json"),
        "bent_angles": [5.1, 6.0],
        "paths": ["spline", "nmpc"],
        "controllers": ["pid"],
        "seeds": len(SEEDS),
        "screen_seeds": 2,
        "top_k": 2,
        "noise": "realistic",
    }
    doc, planner = run_plan(req, tmp_path / "plan", cache=cache)
    assert doc["status"] == "done"
    assert doc["seeds"]["confirm"] == SEEDS
    rec = doc["recommended"]
    top = doc["ranking"][0]
    assert top["stage"] == "confirmed" and top["seeds"] == SEEDS
    assert rec["option"] == top["option"] and rec["median_m"] == top["median_m"]
    assert rec["median_m"] <= thesis[best_name], (rec, thesis)
    # the plan reused the thesis runs it shares (5.1° PID on spline and on the NMPC path)
    assert planner.cached >= 2 * 2
    # the recommended scenario is what `drilltwin run` loads, and it is the option's scenario
    sc = load_scenario(tmp_path / "plan" / RECOMMENDED)
    o = rec["option"]
    assert (sc.bha.bent_angle_deg, sc.path.method, sc.controller.kind) == (
        o["bent_angle_deg"],
        o["path"],
        o["controller"],
    )
    assert (
        run_key(sc, 1) == planner.run_keys[(Option(**{k: o[k] for k in Option.__annotations__}), 1)]
    )
    print("thesis medians", thesis, "recommended", rec)


def test_a_target_set_out_of_reach_of_5_1_gets_a_larger_bent_angle(hard_plan):
    doc, _planner, out = hard_plan
    floors = {f["bent_angle_deg"]: f for f in doc["floors"]}
    tol = doc["tolerances_m"]
    # out of reach of the thesis BHA: its best path misses the second target by more than the
    # bit's radius; the 6° BHA can pass within it of every target
    assert floors[5.1]["floor_misses_m"][1] > tol[1]
    assert all(m < t for m, t in zip(floors[6.0]["floor_misses_m"], tol, strict=True))
    assert floors[6.0]["floor_m"] < 0.5 * floors[5.1]["floor_m"]
    rows = {r["option"]["bent_angle_deg"]: r for r in doc["ranking"]}
    assert all(r["stage"] == "confirmed" and r["seeds"] == [1, 2, 3] for r in rows.values())
    assert doc["recommended"]["option"]["bent_angle_deg"] == 6.0
    assert rows[6.0]["median_m"] < rows[5.1]["median_m"]
    # each row shows its BHA's floor beside the simulated scores
    assert rows[6.0]["floor_m"] == floors[6.0]["floor_m"]
    assert rows[5.1]["above_floor_m"] == pytest.approx(
        rows[5.1]["median_m"] - floors[5.1]["floor_m"]
    )
    # the table and the pictures are there
    lines = (out / PLAN_CSV).read_text().splitlines()
    assert lines[0].startswith("rank,option,") and lines[1].startswith("1,6deg-spline-pid,")
    for f in ("distributions.png", "paths.png"):
        assert (out / f).stat().st_size > 10_000, f
    assert load_scenario(out / RECOMMENDED).bha.bent_angle_deg == 6.0
    assert json.loads((out / "plan.json").read_text()) == doc


def test_a_rerun_skips_finished_runs_and_gives_the_same_plan(hard_plan, tmp_path):
    doc, planner, out = hard_plan
    assert planner.computed == planner.total and planner.cached == 0
    again, p2 = run_plan(HARD_REQUEST, tmp_path, cache=RunCache(out / "cache"))
    assert p2.computed == 0 and p2.cached == p2.total == planner.total
    assert _ranking_figures(again) == _ranking_figures(doc)
    assert again["runs"] == doc["runs"]
