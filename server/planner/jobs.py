"""Plan jobs of the live service: each plan runs in its own process (which drives a local pool),
never on the session thread or in the web server's process; one job at a time per server, with
limits on its size. Progress and results are the job's plan.json, which the planner rewrites
atomically as runs finish; cancelling stops the job's process (SIGTERM: the planner stops its
workers and writes the partial plan).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import tempfile
import threading
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from server.planner.errors import PlanError
from server.planner.files import CACHE_DIR, PLAN_JSON
from server.planner.request import PlanSettings, parse_request

MAX_RUNS = 400  # runs of one job (≈ the 300-run competition-day sweep plus its confirmation)
MAX_SEEDS = 50
CANCEL_WAIT_S = 15.0


class PlanBusy(Exception):
    """A plan is already running on this server."""


def _stop_on_sigterm() -> None:
    def handler(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def job_main(request: dict, out: str, cache_dir: str, workers: int) -> None:
    """The job process: plan `request` into `out` on a local pool of `workers`."""
    _stop_on_sigterm()
    from server.planner.cache import RunCache
    from server.planner.executors import LocalPool
    from server.planner.planner import Planner

    settings = parse_request(request)
    pool = LocalPool(workers)
    try:
        Planner(settings, pool, out, cache=RunCache(cache_dir)).run()
    except KeyboardInterrupt:
        os._exit(130)  # the partial plan is written; skip the interpreter's teardown
    finally:
        pool.close()


@dataclass
class Job:
    id: str
    out: Path
    process: mp.process.BaseProcess
    settings: PlanSettings
    cancelled: bool = False
    error: str | None = field(default=None)

    @property
    def status(self) -> str:
        code = self.process.exitcode
        if code is None:
            return "running"
        if self.cancelled:
            return "cancelled"
        return "done" if code == 0 else "failed"

    def plan(self) -> dict | None:
        try:
            return json.loads((self.out / PLAN_JSON).read_text())
        except (OSError, ValueError):
            return None

    def as_dict(self, with_plan: bool = True) -> dict:
        d = {"id": self.id, "status": self.status, "exitcode": self.process.exitcode}
        if with_plan:
            d["plan"] = self.plan()
        else:
            p = self.plan()
            d["progress"] = None if p is None else p["progress"]
        return d


class PlanJobs:
    """The server's plan jobs (one running at a time), their directories under `root`."""

    def __init__(
        self,
        root: str | Path | None = None,
        workers: int | None = None,
        max_runs: int = MAX_RUNS,
    ) -> None:
        self.root = Path(root) if root else Path(tempfile.mkdtemp(prefix="drilltwin-plans-"))
        self.workers = workers or max(1, (os.cpu_count() or 1) - 1)
        self.max_runs = max_runs
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def running(self) -> Job | None:
        return next((j for j in self._jobs.values() if j.status == "running"), None)

    def check(self, data: dict) -> PlanSettings:
        """The request validated and within the server's limits (PlanError names the field)."""
        s = parse_request(data)
        if len(s.seeds) > MAX_SEEDS:
            raise PlanError(f"seeds: at most {MAX_SEEDS} on this server")
        if s.max_runs > self.max_runs:
            raise PlanError(
                f"seeds: this plan needs up to {s.max_runs} runs; this server allows "
                f"{self.max_runs} per plan (fewer options or seeds, or `drilltwin plan`)"
            )
        return s

    def start(self, data: dict) -> Job:
        """Start a job (PlanError: bad request; PlanBusy: one is running)."""
        settings = self.check(data)
        with self._lock:
            busy = self.running()
            if busy is not None:
                raise PlanBusy(f"plan {busy.id} is running; cancel it or wait for it")
            jid = uuid.uuid4().hex[:12]
            out = self.root / jid
            out.mkdir(parents=True)
            ctx = mp.get_context("spawn")
            proc = ctx.Process(
                target=job_main,
                args=(data, str(out), str(self.root / CACHE_DIR), self.workers),
                name=f"drilltwin-plan-{jid}",
            )
            proc.start()
            job = Job(jid, out, proc, settings)
            self._jobs[jid] = job
            return job

    def get(self, jid: str) -> Job | None:
        return self._jobs.get(jid)

    def list(self) -> list[Job]:
        return list(self._jobs.values())

    def plan_file(self, jid: str | None = None) -> tuple[str, Path] | None:
        """Job `jid`'s plan.json (None: the latest job's), with its id; None: no such job."""
        job = self._jobs.get(jid) if jid is not None else next(reversed(self._jobs.values()), None)
        return None if job is None else (job.id, job.out / PLAN_JSON)

    def cancel(self, jid: str) -> Job | None:
        """Stop job `jid` (its partial plan stays); None if there is no such job."""
        job = self._jobs.get(jid)
        if job is None:
            return None
        if job.process.exitcode is None:
            job.cancelled = True
            job.process.terminate()  # SIGTERM: the planner stops its pool and writes plan.json
            job.process.join(CANCEL_WAIT_S)
            if job.process.exitcode is None:
                job.process.kill()
                job.process.join(5.0)
        return job

    def shutdown(self) -> None:
        """Cancel what runs (server shutdown)."""
        for j in self.list():
            if j.process.exitcode is None:
                self.cancel(j.id)
