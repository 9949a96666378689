"""Run the live service in a background thread on free ports (tests, benchmarks, notebooks).

    with LiveServer(Settings(scenario=sc, port=0, viser_port=0)) as live:
        httpx.get(live.url + "/api/health")

Port 0 everywhere: two servers never share a port. `stop()` ends uvicorn, which stops the
session thread and Viser through the app's lifespan.
"""

from __future__ import annotations

import json
import subprocess
import threading
import time

import httpx
import uvicorn

from server.app import FeedEndingServer, Settings, create_app


def stop_process(proc: subprocess.Popen, grace_s: float = 10.0) -> None:
    """Stop a child process: SIGTERM, then SIGKILL if it has not exited within `grace_s`."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(10)


def follow_feed(url: str, out: list, stop: threading.Event) -> None:
    """Append (arrival wall time s, live state) for each state of the live feed at `url` that
    carries a Frame, until `stop` is set or the server goes away (run it in a thread)."""
    try:
        with httpx.stream("GET", url, timeout=httpx.Timeout(10, read=30)) as r:
            for line in r.iter_lines():
                if stop.is_set():
                    return
                if line.startswith("data: "):
                    st = json.loads(line[6:])
                    if st and st.get("frame"):
                        out.append((time.time(), st))
    except httpx.HTTPError:
        return


class LiveServer:
    def __init__(self, settings: Settings, startup_timeout_s: float = 30.0):
        self.settings = settings
        self.app = create_app(settings)
        self.session = self.app.state.session
        config = uvicorn.Config(
            self.app,
            host=settings.host,
            port=settings.port,
            log_level="warning",
            timeout_graceful_shutdown=1,
            lifespan="on",
        )
        self.server = FeedEndingServer(config, self.app)
        self.thread = threading.Thread(target=self.server.run, name="uvicorn", daemon=True)
        self.startup_timeout_s = startup_timeout_s
        self.port: int | None = None

    @property
    def url(self) -> str:
        return f"http://{self.settings.host}:{self.port}"

    @property
    def viser_port(self) -> int | None:
        return getattr(self.app.state, "viser_port", None)  # the 3-D view's (public) port

    def start(self) -> LiveServer:
        self.thread.start()
        t0 = time.monotonic()
        while not self.server.started:
            if not self.thread.is_alive():
                raise RuntimeError("the live server failed to start")
            if time.monotonic() - t0 > self.startup_timeout_s:
                raise TimeoutError("the live server did not start in time")
            time.sleep(0.02)
        self.port = self.server.servers[0].sockets[0].getsockname()[1]
        return self

    def stop(self, timeout: float = 10.0) -> None:
        self.server.should_exit = True
        self.thread.join(timeout)

    def __enter__(self) -> LiveServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
