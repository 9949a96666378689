"""New runs built off the session thread: the newest request wins.

Building a run (the reference path, the NMPC's solver, the estimator) can take seconds, and the
session thread must keep stepping and publishing meanwhile. `Builds` runs the builds in one
worker thread at a time: a request gets a Future and a generation number; a newer request
supersedes every older one — a waiting request is answered at once (409, superseded), the build
under way is told to stop (its `cancelled()` turns true: a builder checks it between its stages)
and its result, if it still arrives, is dropped. The worker thread ends when nothing is waiting.

A build that raises ends that request with the reason (422 for a scenario that cannot be planned,
500 otherwise) and `failure` keeps the reason for the status; the service goes on.
"""

from __future__ import annotations

import concurrent.futures
import logging
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_core.config import ScenarioError

log = logging.getLogger("drilltwin.builds")


class BuildCancelled(Exception):
    """Raised by a builder that noticed a newer request superseded its build."""


@dataclass
class BuildRequest:
    """One request for a new run. `make(cancelled)` builds it (any thread but the session's)
    and returns what `deliver(request, built)` hands to the session; `what` names it for the
    status and the replies."""

    what: str
    make: Callable[[Callable[[], bool]], Any]
    gen: int = 0
    future: concurrent.futures.Future = field(default_factory=concurrent.futures.Future)
    cancel: threading.Event = field(default_factory=threading.Event)


@dataclass
class BuildFailure:
    what: str
    code: int
    message: str


class Builds:
    """The build worker; see the module docstring.

    `deliver(request, built)` is called on the worker thread with a finished build; it must
    resolve `request.future` (the session queues the swap and resolves it there).
    `reply(ok, code, message)` makes the reply objects; `on_change()` is called whenever what
    is being built changes (the session then publishes its status); `discard(built)` releases
    a build that was superseded after it was made (a rig link's source, say)."""

    def __init__(
        self,
        deliver: Callable[[BuildRequest, Any], None],
        reply: Callable[[bool, int, str], Any],
        on_change: Callable[[], None] = lambda: None,
        discard: Callable[[Any], None] = lambda built: None,
    ):
        self._deliver = deliver
        self._reply = reply
        self._on_change = on_change
        self._discard = discard
        self._lock = threading.Lock()
        self._gen = 0
        self._pending: BuildRequest | None = None
        self._running: BuildRequest | None = None
        self._worker: threading.Thread | None = None
        self._closed = False
        self.failure: BuildFailure | None = None
        self.completed = 0  # builds delivered (for the health read-out)
        self.superseded = 0

    # ------------------------------------------------------------------ any thread
    def request(
        self, what: str, make: Callable[[Callable[[], bool]], Any]
    ) -> concurrent.futures.Future:
        """Queue a build; it supersedes every earlier one. Returns the request's Future."""
        req = BuildRequest(what, make)
        with self._lock:
            if self._closed:
                req.future.set_result(self._reply(False, 503, "the session is shutting down"))
                return req.future
            self._gen += 1
            req.gen = self._gen
            self.failure = None  # a new request: the last failure is no longer the news
            old, self._pending = self._pending, req
            if self._running is not None:
                self._running.cancel.set()
            if self._worker is None or not self._worker.is_alive():
                self._worker = threading.Thread(
                    target=self._work, name="drilltwin-build", daemon=True
                )
                self._worker.start()
        if old is not None:
            self._supersede(old, req)
        self._on_change()
        return req.future

    def is_current(self, req: BuildRequest) -> bool:
        """True while no newer request has come (read by the session before it swaps)."""
        return req.gen == self._gen and not self._closed

    def supersede(self, req: BuildRequest) -> None:
        """Answer `req` as superseded by the newest request."""
        self._supersede(req, None)

    @property
    def building(self) -> str | None:
        """What the newest request still under way builds (None when nothing is)."""
        with self._lock:
            req = self._pending or self._running
            return None if req is None or req.gen != self._gen else req.what

    @property
    def worker_alive(self) -> bool:
        w = self._worker
        return w is not None and w.is_alive()

    def close(self, timeout: float = 5.0) -> None:
        """Refuse new requests, cancel the ones under way, wait for the worker to end."""
        with self._lock:
            self._closed = True
            pending, self._pending = self._pending, None
            if self._running is not None:
                self._running.cancel.set()
            worker = self._worker
        if pending is not None and not pending.future.done():
            pending.future.set_result(self._reply(False, 503, "the session is shutting down"))
        if worker is not None:
            worker.join(timeout)

    # ------------------------------------------------------------------ the worker
    def _supersede(self, req: BuildRequest, by: BuildRequest | None) -> None:
        self.superseded += 1
        if not req.future.done():
            newer = f" ({by.what})" if by is not None else ""
            req.future.set_result(
                self._reply(False, 409, f"{req.what}: superseded by a newer request{newer}")
            )

    def _work(self) -> None:
        while True:
            with self._lock:
                req, self._pending = self._pending, None
                self._running = req
                if req is None:
                    return
            try:
                self._build(req)
            finally:
                with self._lock:
                    self._running = None
                self._on_change()

    def _build(self, req: BuildRequest) -> None:
        def cancelled() -> bool:
            return req.cancel.is_set() or not self.is_current(req)

        try:
            if cancelled():
                raise BuildCancelled
            built = req.make(cancelled)
        except BuildCancelled:
            self._supersede(req, None)
            return
        except Exception as exc:  # a build must never take the worker (or the service) down
            self._fail(req, exc)
            return
        if cancelled():
            self._discard(built)
            self._supersede(req, None)
            return
        self.completed += 1
        self.failure = None
        self._deliver(req, built)

    def _fail(self, req: BuildRequest, exc: Exception) -> None:
        if isinstance(exc, ScenarioError):
            code, message = 422, str(exc).removeprefix("scenario: ").replace("(top level): ", "")
        elif isinstance(exc, (ValueError, ArithmeticError, np.linalg.LinAlgError)):
            code, message = 422, f"the scenario cannot be planned: {exc}"
        else:
            log.error("build %s failed:\n%s", req.what, traceback.format_exc())
            code, message = 500, f"{req.what} failed: {type(exc).__name__}: {exc}"
        message = message[:500]
        if self.is_current(req):
            self.failure = BuildFailure(req.what, code, message)
        if not req.future.done():
            req.future.set_result(self._reply(False, code, message))
