"""What a plan knows so far: its settings, the records of the finished tasks (by key), which
run is which (option, seed), the floors, the confirmed options, the counters; and the ranking
built from that alone (so it does not depend on the executor, the order of arrival or the cache).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from server.planner.request import PlanSettings
from sim_core.planning.options import Option, rank_options


@dataclass
class PlanState:
    settings: PlanSettings
    out: Path
    executor_name: str = "local"
    workers: int = 1
    status: str = "running"  # running | done | interrupted
    records: dict[str, dict] = field(default_factory=dict)  # task key → record
    run_keys: dict[tuple[Option, int], str] = field(default_factory=dict)
    floors: dict[float, dict] = field(default_factory=dict)  # bent angle → floor record
    confirmed: list[Option] | None = None
    total: int = 0
    done: int = 0
    cached: int = 0
    computed: int = 0
    t0: float = field(default_factory=time.perf_counter)

    def book(self, rec: dict, cached: bool) -> None:
        """A finished task's record."""
        self.records[rec["key"]] = rec
        if rec["kind"] == "floor":
            self.floors[float(rec["bent_angle_deg"])] = rec
        self.done += 1
        self.cached += int(cached)
        self.computed += int(not cached)

    def median_run_of(self, row: dict) -> dict | None:
        """The median run (by summed miss; ties by seed) of a ranking row's option on that row's
        seeds (all the seeds once confirmed, the screen seeds before): the run a plot or the 3-D
        view shows for the option. None when no run of it finished."""
        o = row["option"]
        option = Option(o["bent_angle_deg"], o["path"], o["controller"])
        seeds = self.settings.seeds if row["stage"] == "confirmed" else self.settings.screen_seeds
        return median_run(self.runs_of(option, seeds))

    def runs_of(self, option: Option, seeds: tuple[int, ...] | None = None) -> list[dict]:
        """The finished runs of `option` (of `seeds` if given), by seed."""
        recs = [
            self.records[k]
            for (o, sd), k in self.run_keys.items()
            if o == option and k in self.records and (seeds is None or sd in seeds)
        ]
        return sorted(recs, key=lambda r: r["seed"])

    def _ranked(self, options: list[Option], seeds: tuple[int, ...]) -> list[tuple[Option, dict]]:
        s = self.settings
        recs = {o: self.runs_of(o) for o in options}
        return rank_options(recs, s.n_targets, list(s.tolerances_m), list(seeds))

    def screen_ranking(self) -> list[tuple[Option, dict]]:
        return self._ranked(list(self.settings.options), self.settings.screen_seeds)

    def ranking(self) -> list[dict]:
        """Rows best first: the confirmed options (on all the seeds), then the rest (screen)."""
        conf = self.confirmed or []
        rows = [self._row(o, st, "confirmed") for o, st in self._ranked(conf, self.settings.seeds)]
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


def median_run(recs: list[dict]) -> dict | None:
    """The median of the finished runs by summed miss (the lower middle one; ties by seed)."""
    ok = [r for r in recs if r["finished"] and r["score_m"] is not None and r["true_path_i"]]
    if not ok:
        return None
    ok.sort(key=lambda r: (r["score_m"], r["seed"]))
    return ok[(len(ok) - 1) // 2]
