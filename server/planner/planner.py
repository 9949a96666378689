"""The plan in two stages: the floor of every bent angle and a screen of every option with a few
seeds, then the best `top_k` options confirmed with all the seeds; the ranking, written to
plan.json as it grows (a valid, partial plan at every moment), and at the end plan.csv, the
plots and the recommended scenario.

Every run is a task for the executor (local pool or Ray); finished runs are kept in the cache by
the hash of their configuration and not run again. The ranking depends only on the records, so
the same request gives the same ranking on any executor, with or without the cache.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from server.planner import output
from server.planner.cache import RunCache
from server.planner.executors import Executor
from server.planner.request import PlanSettings
from server.planner.runs import floor_task_for, run_task_for
from sim_core.planning.options import Option, option_scenario, rank_options

Progress = Callable[[int, int, str], None]  # (done, total, what just finished)
WRITE_EVERY_S = 1.0


class Planner:
    """One plan: `run()` does both stages and returns the plan (the dict in plan.json)."""

    def __init__(
        self,
        settings: PlanSettings,
        executor: Executor,
        out_dir: str | Path,
        cache: RunCache | None = None,
        progress: Progress | None = None,
    ) -> None:
        self.s = settings
        self.ex = executor
        self.out = Path(out_dir)
        self.cache = cache if cache is not None else RunCache(self.out / "cache")
        self.progress = progress
        self.scenarios = {
            o: option_scenario(settings.base, o, settings.noise) for o in settings.options
        }
        self.records: dict[str, dict] = {}  # task key → record
        self.run_keys: dict[tuple[Option, int], str] = {}
        self.floors: dict[float, dict] = {}
        self.confirmed: list[Option] | None = None
        self.total = len(settings.bent_angles) + settings.max_runs
        self.done = 0
        self.cached = 0
        self.computed = 0
        self.t0 = time.perf_counter()
        self._last_write = 0.0
        self.status = "running"

    # ------------------------------------------------------------------ tasks
    def _run_tasks(self, options: list[Option], seeds: tuple[int, ...]) -> list[dict]:
        tasks = []
        for o in options:
            for sd in seeds:
                if (o, sd) in self.run_keys:
                    continue
                t = run_task_for(o, self.scenarios[o], sd)
                self.run_keys[(o, sd)] = t["key"]
                tasks.append(t)
        return tasks

    def _book(self, rec: dict, cached: bool) -> None:
        self.records[rec["key"]] = rec
        if rec["kind"] == "floor":
            self.floors[float(rec["bent_angle_deg"])] = rec
        self.done += 1
        self.cached += int(cached)
        self.computed += int(not cached)
        if self.progress is not None:
            what = (
                f"floor {rec['bent_angle_deg']:g}°"
                if rec["kind"] == "floor"
                else (f"{rec['option']} seed {rec['seed']}")
            )
            self.progress(self.done, self.total, what + (" (cached)" if cached else ""))
        now = time.perf_counter()
        if now - self._last_write >= WRITE_EVERY_S:
            self.write()

    def _execute(self, tasks: list[dict]) -> None:
        todo = []
        for t in tasks:
            rec = self.cache.get(t["key"])
            if rec is None:
                todo.append(t)
            else:
                self._book(rec, cached=True)
        for rec in self.ex.imap(todo):
            self.cache.put(rec["key"], rec)
            self._book(rec, cached=False)

    # ------------------------------------------------------------------ ranking
    def _records_by_option(self, options: list[Option]) -> dict[Option, list[dict]]:
        out: dict[Option, list[dict]] = {o: [] for o in options}
        for (o, _sd), key in self.run_keys.items():
            if o in out and key in self.records:
                out[o].append(self.records[key])
        return out

    def screen_ranking(self) -> list[tuple[Option, dict]]:
        recs = self._records_by_option(list(self.s.options))
        return rank_options(
            recs, self.s.n_targets, list(self.s.tolerances_m), list(self.s.screen_seeds)
        )

    def ranking(self) -> list[dict]:
        """Rows best first: the confirmed options (on all the seeds), then the rest (screen)."""
        rows = []
        conf = self.confirmed or []
        if conf:
            recs = self._records_by_option(conf)
            ranked = rank_options(
                recs, self.s.n_targets, list(self.s.tolerances_m), list(self.s.seeds)
            )
            rows += [self._row(o, st, "confirmed") for o, st in ranked]
        rows += [self._row(o, st, "screen") for o, st in self.screen_ranking() if o not in conf]
        for i, r in enumerate(rows):
            r["rank"] = i + 1
        return rows

    def _row(self, option: Option, stats: dict, stage: str) -> dict:
        fl = self.floors.get(option.bent_angle_deg)
        floor_m = None if fl is None else fl["floor_m"]
        med = stats.get("median_m")
        gap = None if floor_m is None or med is None else med - floor_m
        return {
            "option": option.as_dict(),
            "stage": stage,
            **stats,
            "floor_m": floor_m,
            "above_floor_m": gap,
        }

    # ------------------------------------------------------------------ the plan
    def plan_dict(self) -> dict:
        rows = self.ranking()
        rec = None
        if self.status == "done" and rows and rows[0]["stage"] == "confirmed":
            rec = {
                "option": rows[0]["option"],
                "median_m": rows[0]["median_m"],
                "scenario_file": output.RECOMMENDED,
            }
        return output.plan_document(self, rows, rec)

    def write(self) -> dict:
        self._last_write = time.perf_counter()
        doc = self.plan_dict()
        output.write_json_atomic(self.out / output.PLAN_JSON, doc)
        return doc

    def run(self) -> dict:
        """Both stages; on Ctrl-C (KeyboardInterrupt) the workers are stopped, the partial plan
        written with status "interrupted", and the interrupt raised again."""
        self.out.mkdir(parents=True, exist_ok=True)
        self.write()
        try:
            floors = [floor_task_for(self.s.base, a) for a in self.s.bent_angles]
            self._execute(floors + self._run_tasks(list(self.s.options), self.s.screen_seeds))
            self.confirmed = [o for o, _ in self.screen_ranking()[: self.s.top_k]]
            self._execute(self._run_tasks(self.confirmed, self.s.seeds))
        except BaseException:
            self.status = "interrupted"
            self.ex.terminate()
            self.write()
            output.write_tables(self)
            raise
        self.status = "done"
        doc = self.write()
        output.write_tables(self)
        output.write_recommended(self, doc)
        return doc
