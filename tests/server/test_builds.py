"""The build worker on its own: newest request wins, superseded builds are dropped (and
released), failures are answered with their reason, the worker thread ends when idle."""

from __future__ import annotations

import threading

from server.builds import Builds
from sim_core.config import ScenarioError
from tests.server.conftest import wait_for


def _reply(ok: bool, code: int, message: str):
    return (ok, code, message)


def _builds():
    delivered, discarded = [], []

    def deliver(req, built):
        delivered.append(built)
        req.future.set_result((True, 200, f"{req.what}: {built}"))

    b = Builds(deliver, _reply, discard=discarded.append)
    return b, delivered, discarded


def test_a_build_is_delivered_and_the_worker_ends():
    b, delivered, _ = _builds()
    assert b.request("one", lambda cancelled: 1).result(5) == (True, 200, "one: 1")
    assert delivered == [1]
    wait_for(lambda: not b.worker_alive, what="the worker to end")
    assert b.building is None


def test_a_build_that_ignores_cancel_is_dropped_and_released():
    b, delivered, discarded = _builds()
    go, started = threading.Event(), threading.Event()

    def stubborn(cancelled):  # never looks at cancelled(): finishes, then is dropped
        started.set()
        go.wait(5)
        return "old"

    first = b.request("first", stubborn)
    started.wait(5)
    second = b.request("second", lambda cancelled: "new")
    assert b.building == "second"
    go.set()
    assert first.result(5)[1] == 409
    assert second.result(5) == (True, 200, "second: new")
    assert delivered == ["new"] and discarded == ["old"]


def test_failures_are_answered_with_the_reason():
    b, _, _ = _builds()

    def bad_field(cancelled):
        raise ScenarioError("scenario: targets: must be in order of increasing depth z")

    def unplannable(cancelled):
        raise ValueError("no path")

    def bug(cancelled):
        raise RuntimeError("broke")

    assert b.request("t", bad_field).result(5) == (
        False,
        422,
        "targets: must be in order of increasing depth z",
    )
    assert b.request("t", unplannable).result(5)[1:] == (
        422,
        "the scenario cannot be planned: no path",
    )
    ok, code, msg = b.request("targets", bug).result(5)
    assert (ok, code) == (False, 500) and "RuntimeError: broke" in msg
    assert b.failure is not None and "broke" in b.failure.message
    assert b.request("t", lambda c: 2).result(5)[0]
    assert b.failure is None
    wait_for(lambda: not b.worker_alive, what="the worker to end")


def test_close_refuses_new_requests_and_cancels_the_one_under_way():
    b, _, _ = _builds()
    started = threading.Event()

    def polite(cancelled):
        started.set()
        while not cancelled():
            threading.Event().wait(0.01)
        from server.builds import BuildCancelled

        raise BuildCancelled

    fut = b.request("x", polite)
    started.wait(5)
    b.close(timeout=5)
    assert not b.worker_alive
    assert fut.result(1)[1] == 409
    assert b.request("y", lambda c: 1).result(1)[1] == 503
