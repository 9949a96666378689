"""The service's shutdown: open live feeds end inside the graceful-shutdown time, no error logged."""

from __future__ import annotations

import logging
import threading
import time

import httpx

from server.app import Settings
from server.testing import LiveServer
from tests.server.conftest import s3_noisy, wait_for


class _Records(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_shutdown_with_open_feeds_logs_no_error_and_ends_the_streams():
    srv = LiveServer(Settings(scenario=s3_noisy(), port=0, viser_port=0, speed=5.0))
    # uvicorn's own logger (it does not propagate); after the server's config set up logging
    got = _Records()
    uv = logging.getLogger("uvicorn.error")
    uv.addHandler(got)
    srv.start()
    ended: list[str] = []
    lines: list[list[str]] = [[], [], []]  # each reader's own

    def reader(mine: list[str]) -> None:
        try:
            with httpx.stream("GET", srv.url + "/api/feed", timeout=30) as r:
                for line in r.iter_lines():
                    mine.append(line)
            ended.append("ended")
        except httpx.HTTPError as exc:
            ended.append(f"{type(exc).__name__}: {exc}")

    readers = [threading.Thread(target=reader, args=(m,), daemon=True) for m in lines]
    try:
        for t in readers:
            t.start()
        # every stream open and flowing (on a loaded machine one reader may connect late)
        wait_for(
            lambda: all(sum(x.startswith("data:") for x in m) >= 2 for m in lines),
            what="feed messages on every stream",
        )
    finally:
        t0 = time.monotonic()
        srv.stop()
        took = time.monotonic() - t0
        uv.removeHandler(got)
    for t in readers:
        t.join(5)
    errors = [r.getMessage() for r in got.records if r.levelno >= logging.ERROR]
    assert not errors, errors
    assert ended == ["ended"] * 3  # each stream finished cleanly, none was cut
    assert took < 1.0, took  # well inside the graceful-shutdown timeout (1 s here)
