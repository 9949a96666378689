"""The plan in two stages: the floor of every bent angle and a screen of every option with a few
seeds, then the best `top_k` options confirmed with all the seeds; plan.json rewritten as the
runs finish (a valid, partial plan at every moment), and at the end plan.csv, the plots and the
recommended scenario.

Every run is a task for the executor (local pool or Ray); finished runs are kept in the cache by
the hash of their configuration and not run again. The ranking depends only on the records
(`state.PlanState`), so the same request gives the same ranking on any executor, with or
without the cache.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from server.planner import output
from server.planner.cache import RunCache
from server.planner.executors import Executor
from server.planner.files import CACHE_DIR, PLAN_JSON
from server.planner.request import PlanSettings
from server.planner.runs import floor_task_for, run_task_for
from server.planner.state import PlanState
from sim_core.planning.options import Option, option_scenario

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
        out = Path(out_dir)
        self.cache = cache if cache is not None else RunCache(out / CACHE_DIR)
        self.progress = progress
        self.state = PlanState(settings, out, executor.name, executor.workers)
        self.state.total = len(settings.bent_angles) + settings.max_runs
        self.scenarios = {
            o: option_scenario(settings.base, o, settings.noise) for o in settings.options
        }
        self._last_write = 0.0

    # the counters, for callers and tests
    @property
    def total(self) -> int:
        return self.state.total

    @property
    def cached(self) -> int:
        return self.state.cached

    @property
    def computed(self) -> int:
        return self.state.computed

    @property
    def run_keys(self) -> dict[tuple[Option, int], str]:
        return self.state.run_keys

    # ------------------------------------------------------------------ tasks
    def _run_tasks(self, options: list[Option], seeds: tuple[int, ...]) -> list[dict]:
        tasks = []
        for o in options:
            for sd in seeds:
                if (o, sd) in self.state.run_keys:
                    continue
                t = run_task_for(o, self.scenarios[o], sd)
                self.state.run_keys[(o, sd)] = t["key"]
                tasks.append(t)
        return tasks

    def _book(self, rec: dict, cached: bool) -> None:
        st = self.state
        st.book(rec, cached)
        if self.progress is not None:
            if rec["kind"] == "floor":
                what = f"floor {rec['bent_angle_deg']:g}°"
            else:
                what = f"{rec['option']} seed {rec['seed']}"
            self.progress(st.done, st.total, what + (" (cached)" if cached else ""))
        if time.perf_counter() - self._last_write >= WRITE_EVERY_S:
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

    # ------------------------------------------------------------------ the plan
    def write(self) -> dict:
        """plan.json as it stands (atomically)."""
        self._last_write = time.perf_counter()
        doc = output.plan_document(self.state)
        output.write_json_atomic(self.state.out / PLAN_JSON, doc)
        return doc

    def run(self) -> dict:
        """Both stages; on Ctrl-C (KeyboardInterrupt) the workers are stopped, the partial plan
        written with status "interrupted", and the interrupt raised again."""
        st = self.state
        st.out.mkdir(parents=True, exist_ok=True)
        self.write()
        try:
            floors = [floor_task_for(self.s.base, a) for a in self.s.bent_angles]
            self._execute(floors + self._run_tasks(list(self.s.options), self.s.screen_seeds))
            st.confirmed = [o for o, _ in st.screen_ranking()[: self.s.top_k]]
            self._execute(self._run_tasks(st.confirmed, self.s.seeds))
        except BaseException:
            st.status = "interrupted"
            self.ex.terminate()
            self.write()
            output.write_tables(st)
            raise
        st.status = "done"
        doc = self.write()
        output.write_tables(st)
        output.write_recommended(st, doc)
        return doc
