"""`server/planner/executors.py`: the same plan on a local Ray head (127.0.0.1, 2 CPUs) and on
the local pool gives identical results; without Ray, `--ray` says how to install it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from server.planner.executors import RAY_INSTALL_HINT, PlanError, make_executor
from server.planner.local_ray import RAY_ENV
from tests.server.planner.conftest import HARD_REQUEST, ROOT

RESULT_FIELDS = (
    "score_m",
    "target_errors_m",
    "finished",
    "sim_time_s",
    "fallbacks",
    "safety_sequences",
)


@pytest.mark.slow
def test_ray_and_the_local_pool_give_identical_results(hard_plan, ray_head, tmp_path):
    doc_pool, _p_pool, _ = hard_plan
    r = HARD_REQUEST
    cmd = [sys.executable, "-m", "server.cli", "plan", "--targets", json.dumps(r["targets"]),
           "--bent-angles", ",".join(map(str, r["bent_angles"])), "--paths", ",".join(r["paths"]),
           "--controllers", ",".join(r["controllers"]), "--seeds", str(r["seeds"]),
           "--screen-seeds", str(r["screen_seeds"]), "--top-k", str(r["top_k"]),
           "--ray", ray_head, "--quiet", "--out", str(tmp_path)]  # fmt: skip
    env = os.environ | RAY_ENV | {"PYTHONPATH": str(ROOT)}
    got = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert got.returncode == 0, got.stderr
    doc_ray = json.loads((tmp_path / "plan.json").read_text())
    assert doc_ray["progress"]["executor"] == "ray" and doc_ray["progress"]["workers"] == 2
    assert doc_ray["progress"]["computed"] == doc_ray["progress"]["total"]  # no cache used

    def runs(doc):
        return [{k: r[k] for k in ("option", "seed") + RESULT_FIELDS} for r in doc["runs"]]

    def floors(doc):
        return [{k: v for k, v in f.items() if k != "solve_time_s"} for f in doc["floors"]]

    assert runs(doc_ray) == runs(doc_pool)
    assert floors(doc_ray) == floors(doc_pool)
    assert doc_ray["ranking"] == doc_pool["ranking"]
    assert doc_ray["recommended"] == doc_pool["recommended"]


def test_ray_missing_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray → ModuleNotFoundError
    with pytest.raises(PlanError) as exc:
        make_executor(ray_address="auto")
    assert str(exc.value) == f"--ray: {RAY_INSTALL_HINT}"
    assert 'pip install "drilltwin[cluster]"' in str(exc.value)
