"""Shared plans for the planner tests: one small plan on the local pool (reused by the cache and
the Ray tests), and a local Ray head on 127.0.0.1 with 2 CPUs (skipped when Ray is missing)."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from server.planner.cache import RunCache
from server.planner.executors import LocalPool
from server.planner.planner import Planner
from server.planner.request import parse_request

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"

#: A target set the 5.1° BHA cannot reach but a 6° one can: S3 with its second target 1 cm
#: further north (floor 0.033 m at 5.1°, the second target 2.2 cm off; 0.011 m at 6°, every
#: target within the bit's radius). A larger bend (8°) would reach it too, but rotating with the
#: drill pipe bent that tightly trips the twist-off limit (sim_core/mechanics.py).
HARD_TARGETS = [[0.0, 0.0, 0.2], [0.08, 0.0, 0.5], [0.2, 0.05, 0.8]]
HARD_REQUEST = {
    "targets": HARD_TARGETS,
    "bent_angles": [5.1, 6.0],
    "paths": ["spline"],
    "controllers": ["pid"],
    "seeds": 3,
    "screen_seeds": 2,
    "top_k": 2,
}

#: Ray without token authentication, on the loopback only (a test cluster of this machine).
RAY_ENV = {"RAY_AUTH_MODE": "disabled", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


def run_plan(request: dict, out: Path, executor=None, cache: RunCache | None = None) -> tuple:
    """Plan `request` into `out`; returns (plan dict, planner)."""
    ex = executor or LocalPool(2)
    planner = Planner(parse_request(request), ex, out, cache=cache)
    try:
        doc = planner.run()
    finally:
        ex.close()
    return doc, planner


@pytest.fixture(scope="session")
def hard_plan(tmp_path_factory):
    """The hard target set planned on the local pool (2 workers): (plan, planner, out dir)."""
    out = tmp_path_factory.mktemp("hard-plan")
    doc, planner = run_plan(HARD_REQUEST, out)
    return doc, planner, out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def ray_head():
    """`ray start --head` on 127.0.0.1 with 2 CPUs; yields its address; stopped afterwards."""
    pytest.importorskip("ray", reason='needs Ray: pip install "drilltwin[cluster]"')
    ray_bin = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    if not Path(ray_bin).exists():
        pytest.skip("Ray is installed but its `ray` command is not on PATH")
    port = _free_port()
    env = os.environ | RAY_ENV | {"PYTHONPATH": str(ROOT)}
    log = open(os.devnull, "wb")  # noqa: SIM115 (closed in teardown)
    proc = subprocess.Popen(
        [ray_bin, "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--num-cpus", "2", "--include-dashboard=false", "--disable-usage-stats", "--block"],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    address = f"127.0.0.1:{port}"
    try:
        t0 = time.monotonic()
        while True:  # the GCS listens once the head is up
            if proc.poll() is not None:
                pytest.skip(f"the Ray head did not start (exit {proc.returncode})")
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
            except OSError:
                if time.monotonic() - t0 > 90:
                    raise AssertionError("the Ray head did not come up in 90 s") from None
                time.sleep(0.5)
        time.sleep(2.0)  # the raylet registers after the GCS
        yield address
    finally:
        proc.terminate()  # the head drains and stops its raylet and workers
        try:
            proc.wait(timeout=45)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            proc.wait()
        log.close()
