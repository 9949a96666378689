"""Shared plans for the planner tests: one small plan on the local pool (reused by the cache and
the Ray tests), and a local Ray head on 127.0.0.1 with 2 CPUs (skipped when Ray is missing)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from server.planner.cache import RunCache
from server.planner.executors import LocalPool
from server.planner.local_ray import RAY_ENV, LocalRayHead
from server.planner.planner import Planner
from server.planner.request import parse_request

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"

# Ray reads RAY_AUTH_MODE once, when it is first imported (token authentication is on by default
# from Ray 2.5x), and the test process imports it in the first fixture or test that needs it. The
# private heads the tests start have authentication off: say so before any test imports Ray.
os.environ.update(RAY_ENV)

#: A target set the 5.1° BHA cannot reach but a 6° one can: S3 with its second target 1 cm
#: further north (floor 0.033 m at 5.1°, the second target 2.2 cm off; 0.011 m at 6°, every
#: target within the bit's radius). A larger bend (8°) would reach it too, but rotating with the
#: drill pipe bent that tightly trips the twist-off limit (sim_core/mechanics.py).
HARD_TARGETS = [[0.0, 0.0, 0.2], [0.08, 0.0, 0.5], [0.2, 0.05, 0.8]]
#: S3's targets, and a plan of them small enough for the live service's tests (one option)
S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]]
SMALL_REQUEST = {
    "targets": S3,
    "bent_angles": [6.0],
    "paths": ["spline"],
    "controllers": ["pid"],
    "seeds": 2,
    "screen_seeds": 1,
    "top_k": 1,
}
HARD_REQUEST = {
    "targets": HARD_TARGETS,
    "bent_angles": [5.1, 6.0],
    "paths": ["spline"],
    "controllers": ["pid"],
    "seeds": 3,
    "screen_seeds": 2,
    "top_k": 2,
}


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


@pytest.fixture(scope="session")
def ray_head():
    """A private Ray head on 127.0.0.1 with 2 CPUs (`LocalRayHead`); yields its address. Stopped
    afterwards with every process it started (the `ray::` workers too)."""
    pytest.importorskip("ray", reason='needs Ray: pip install "drilltwin[cluster]"')
    head = LocalRayHead(cpus=2, env={"PYTHONPATH": str(ROOT)})
    try:
        head.start()
    except FileNotFoundError as exc:
        pytest.skip(f"Ray is installed but {exc}")
    except RuntimeError as exc:
        if "did not start" in str(exc):  # the head exited at once (no Ray on this platform)
            pytest.skip(str(exc))
        raise
    try:
        yield head.address
    finally:
        head.stop()
