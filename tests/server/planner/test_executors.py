"""`server/planner/executors.py`: the same plan on a local Ray head (127.0.0.1, 2 CPUs) and on
the local pool gives identical results; without Ray, `--ray` says how to install it."""

from __future__ import annotations

import sys

import pytest

from server.planner.executors import RAY_INSTALL_HINT, PlanError, make_executor
from tests.server.planner.conftest import HARD_REQUEST, RAY_ENV, run_plan

RESULT_FIELDS = (
    "score_m",
    "target_errors_m",
    "finished",
    "sim_time_s",
    "fallbacks",
    "safety_sequences",
)


@pytest.mark.slow
def test_ray_and_the_local_pool_give_identical_results(hard_plan, ray_head, tmp_path, monkeypatch):
    for k, v in RAY_ENV.items():
        monkeypatch.setenv(k, v)
    doc_pool, p_pool, _ = hard_plan
    ex = make_executor(ray_address=ray_head)
    assert ex.name == "ray" and ex.workers == 2
    doc_ray, p_ray = run_plan(HARD_REQUEST, tmp_path, executor=ex)
    assert p_ray.computed == p_ray.total  # nothing came from a cache
    assert doc_ray["progress"]["executor"] == "ray"
    strip = [{k: r[k] for k in ("option", "seed") + RESULT_FIELDS} for r in doc_ray["runs"]]
    assert strip == [
        {k: r[k] for k in ("option", "seed") + RESULT_FIELDS} for r in doc_pool["runs"]
    ]
    assert doc_ray["ranking"] == doc_pool["ranking"]

    def floors(doc):
        return [{k: v for k, v in f.items() if k != "solve_time_s"} for f in doc["floors"]]

    assert floors(doc_ray) == floors(doc_pool)
    assert doc_ray["recommended"] == doc_pool["recommended"]


def test_ray_missing_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray → ModuleNotFoundError
    with pytest.raises(PlanError) as exc:
        make_executor(ray_address="auto")
    assert str(exc.value) == f"--ray: {RAY_INSTALL_HINT}"
    assert 'pip install "drilltwin[cluster]"' in str(exc.value)
