"""Where a plan's tasks run: a local process pool (the default) or a Ray cluster.

Both take the same tasks (`runs.run_task`) and yield the records as they finish, in any order;
the planner sorts them out by key, so the results do not depend on the executor. No scheduling
of our own: `multiprocessing.Pool.imap_unordered` locally, Ray's tasks and `ray.wait` on a
cluster.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import socket
from collections.abc import Iterable, Iterator
from typing import Protocol

from server.planner.errors import PlanError
from server.planner.runs import ignore_sigint, run_task

RAY_INSTALL_HINT = (
    'Ray is not installed; install the cluster extra: pip install "drilltwin[cluster]"'
)


class Executor(Protocol):
    workers: int
    name: str

    def imap(self, tasks: Iterable[dict]) -> Iterator[dict]: ...

    def terminate(self) -> None: ...

    def close(self) -> None: ...


class LocalPool:
    """`workers` processes on this machine, forked from a clean server process that has the
    simulation imported (fast to start, no state or threads shared with the caller)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self._pool = None

    def _get(self):
        if self._pool is None:
            ctx = mp.get_context("forkserver")
            ctx.set_forkserver_preload(["server.planner.runs"])
            self._pool = ctx.Pool(self.workers, initializer=ignore_sigint)
        return self._pool

    def imap(self, tasks: Iterable[dict]) -> Iterator[dict]:
        tasks = list(tasks)
        if not tasks:
            return iter(())
        return self._get().imap_unordered(run_task, tasks, chunksize=1)

    def terminate(self) -> None:
        """Stop the workers now (running tasks are lost)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None


class RayExecutor:
    """The same tasks as Ray tasks on the cluster at `address` ("auto": the one this machine
    belongs to). Every node needs drilltwin installed (the same version as here)."""

    name = "ray"

    def __init__(self, address: str) -> None:
        try:
            import ray
        except ModuleNotFoundError:
            raise PlanError(f"--ray: {RAY_INSTALL_HINT}") from None
        self._ray = ray
        self._own = not ray.is_initialized()
        if self._own:
            _probe(address)
            try:
                ray.init(address=address, log_to_driver=False, logging_level="ERROR")
            except Exception as exc:  # Ray raises ConnectionError, ValueError, RuntimeError, …
                msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise PlanError(
                    f"--ray: cannot connect to the cluster at {address!r} ({msg})"
                ) from None
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
        self._pending: list = []

    def imap(self, tasks: Iterable[dict]) -> Iterator[dict]:
        ray = self._ray
        self._pending = [self._remote.remote(t) for t in tasks]
        while self._pending:
            done, self._pending = ray.wait(self._pending, num_returns=1, timeout=1.0)
            for ref in done:
                yield ray.get(ref)

    def terminate(self) -> None:
        for ref in self._pending:
            self._ray.cancel(ref, force=True)
        self._pending = []
        self.close()

    def close(self) -> None:
        if self._own and self._ray.is_initialized():
            self._ray.shutdown()
        self._own = False


def _probe(address: str, timeout_s: float = 5.0) -> None:
    """For a host:port address, check that something listens there (Ray itself retries an
    address that does not answer for minutes)."""
    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return  # "auto", "local", "ray://…": Ray resolves these itself
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise PlanError(
            f"--ray: cannot connect to the cluster at {address!r} ({exc.strerror or exc})"
        ) from None


def make_executor(workers: int | None = None, ray_address: str | None = None) -> Executor:
    """The local pool, or Ray when an address is given (PlanError when it cannot be used)."""
    if ray_address:
        return RayExecutor(ray_address)
    return LocalPool(workers)
