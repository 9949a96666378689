"""What a plan writes into its directory: plan.json (the whole plan, rewritten atomically as it
grows), plan.csv (the ranked table), the plots and the recommended plan as a scenario YAML that
`drilltwin run` and `drilltwin serve --scenario` load."""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path

import yaml

from server.planner.files import DISTRIBUTIONS_PNG, PATHS_PNG, PLAN_CSV, RECOMMENDED
from server.planner.state import PlanState
from sim_core.planning.options import Option, option_scenario

PLAN_SCHEMA = 1
CANDIDATE_PATHS = 5  # best options whose paths plan.json carries (for the 3-D view)


def write_json_atomic(path: Path, doc: dict) -> None:
    """Write `doc` as JSON through a temporary file and a rename (never a half-written file)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=False))
    os.replace(tmp, path)


def _run_row(rec: dict) -> dict:
    keep = (
        "option", "seed", "score_m", "target_errors_m", "finished", "sim_time_s", "wall_time_s",
        "fallbacks", "safety_sequences",
    )  # fmt: skip
    return {k: rec.get(k) for k in keep}


def recommendation(rows: list[dict], status: str) -> dict | None:
    """The best confirmed option of a finished plan (None while running or when interrupted)."""
    if status != "done" or not rows or rows[0]["stage"] != "confirmed":
        return None
    top = rows[0]
    return {"option": top["option"], "median_m": top["median_m"], "scenario_file": RECOMMENDED}


def candidates(p: PlanState, rows: list[dict], n: int = CANDIDATE_PATHS) -> list[dict]:
    """The paths of the best `n` ranked options that have a finished run, best first: the
    option's reference path and the true path of its median run (`PlanState.median_run_of`),
    points in {I} (x north, y east, z down; m), thinned as the run records keep them."""
    out = []
    for r in rows:
        if len(out) >= n:
            break
        run = p.median_run_of(r)
        if run is None:
            continue
        out.append(
            {
                "rank": r["rank"],
                "option": r["option"],
                "stage": r["stage"],
                "median_m": r.get("median_m"),
                "seed": run["seed"],
                "score_m": run["score_m"],
                "ref_path_i": run["ref_path_i"],
                "true_path_i": run["true_path_i"],
            }
        )
    return out


def plan_document(p: PlanState) -> dict:
    """The plan as one JSON-ready dict (see README "Planning")."""
    s = p.settings
    rows = p.ranking()
    recommended = recommendation(rows, p.status)
    runs = sorted(
        (_run_row(p.records[k]) for k in p.run_keys.values() if k in p.records),
        key=lambda r: (r["option"], r["seed"]),
    )
    floors = [
        {k: v for k, v in p.floors[a].items() if k not in ("path_i", "key", "kind")}
        for a in sorted(p.floors)
    ]
    return {
        "schema": PLAN_SCHEMA,
        "status": p.status,
        "progress": {
            "done": p.done,
            "total": p.total,
            "cached": p.cached,
            "computed": p.computed,
            "elapsed_s": round(time.perf_counter() - p.t0, 3),
            "executor": p.executor_name,
            "workers": p.workers,
        },
        "request": s.request.model_dump(mode="json"),
        "targets": s.base.targets,
        "tolerances_m": list(s.tolerances_m),
        "noise": s.noise,
        "seeds": {"screen": list(s.screen_seeds), "confirm": list(s.seeds)},
        "top_k": s.top_k,
        "options": [o.as_dict() for o in s.options],
        "floors": floors,
        "ranking": rows,
        "recommended": recommended,
        "runs": runs,
        "candidates": candidates(p, rows),
        "files": {
            "csv": PLAN_CSV,
            "distributions": DISTRIBUTIONS_PNG,
            "paths": PATHS_PNG,
            "recommended": RECOMMENDED if recommended else None,
        },
    }


def write_csv(path: Path, rows: list[dict], n_targets: int) -> None:
    """The ranked table, one row per option."""
    head = [
        "rank", "option", "bent_angle_deg", "path", "controller", "stage", "runs", "median_m",
        "p90_m", "worst_m", "floor_m", "above_floor_m",
    ]  # fmt: skip
    head += [f"target{i + 1}_median_m" for i in range(n_targets)]
    head += [f"target{i + 1}_within_tolerance" for i in range(n_targets)]
    head += ["time_to_finish_s", "unfinished", "fallbacks", "safety_sequences"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for r in rows:
            o = r["option"]
            tm = r.get("target_median_m") or [None] * n_targets
            tw = r.get("target_within_tolerance") or [None] * n_targets
            w.writerow(
                [r["rank"], o["key"], o["bent_angle_deg"], o["path"], o["controller"], r["stage"]]
                + [r.get(k) for k in ("runs", "median_m", "p90_m", "worst_m")]
                + [r.get("floor_m"), r.get("above_floor_m")]
                + list(tm)
                + list(tw)
                + [r.get(k) for k in ("time_to_finish_s", "unfinished", "fallbacks")]
                + [r.get("safety_sequences")]
            )


def write_tables(p: PlanState) -> None:
    """plan.csv and the plots from the plan so far."""
    rows = p.ranking()
    write_csv(p.out / PLAN_CSV, rows, p.settings.n_targets)
    if any(r.get("runs") for r in rows):
        from server.planner import plots  # matplotlib only when there is something to draw

        plots.write_plots(p, rows)


def write_recommended(p: PlanState, doc: dict) -> Path | None:
    """The recommended option's scenario as YAML (None when the plan recommends nothing)."""
    rec = doc.get("recommended")
    if not rec:
        return None
    o = rec["option"]
    option = Option(o["bent_angle_deg"], o["path"], o["controller"])
    row = doc["ranking"][0]
    sc = option_scenario(p.settings.base, option, p.settings.noise)
    desc = (
        f"Recommended by drilltwin plan: {option.key}, median summed miss "
        f"{row['median_m']:.4f} m over {row['runs']} seeds (p90 {row['p90_m']:.4f} m)."
    )
    sc = sc.model_copy(update={"name": f"plan-{option.key}", "description": desc})
    data = sc.model_dump(mode="json", exclude_defaults=True)
    data.setdefault("targets", sc.targets)
    floor = "" if row["floor_m"] is None else f"{row['floor_m']:.4f} m"
    head = (
        f"# {desc}\n# Floor of the {option.bent_angle_deg:g}° BHA (summed horizontal miss): "
        f"{floor}. Load it: drilltwin run {RECOMMENDED} | "
        f"drilltwin serve --scenario {RECOMMENDED}\n"
    )
    path = p.out / RECOMMENDED
    path.write_text(head + yaml.safe_dump(data, sort_keys=False))
    return path
