"""Shared test helpers: the project's scenarios, loaded once."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@cache
def _load(name: str):
    from sim_core.config import load_scenario

    return load_scenario(SCENARIOS / f"{name}.yaml")


@pytest.fixture(scope="session", autouse=True)
def _compiled_loop_kernels():
    """Compile the loop's numba kernels (or load them from numba's on-disk cache) once, before
    any test times a twin's build: the first compile of the EKF step takes ~20 s."""
    from sim_core.config import scenario_from_dict
    from sim_core.twin import Twin

    tw = Twin(scenario_from_dict({"targets": [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5]]}))
    tw.step()


@pytest.fixture
def scenario():
    """scenario('s1-simple') → the validated Scenario of scenarios/s1-simple.yaml."""
    return _load


@cache
def run_scenario(name: str, seed: int | None = None):
    """Run a project scenario once per test session (cached); returns the RunResult."""
    from sim_core.twin import Twin

    sc = _load(name)
    return Twin(sc, seed=seed).run()


@cache
def surveyed_run():
    """s1-simple with surveys every DEFAULT_SURVEY_INTERVAL_M, run once per test session."""
    from sim_core.config import DEFAULT_SURVEY_INTERVAL_M
    from sim_core.twin import Twin

    sc = _load("s1-simple")
    op = sc.operation.model_copy(update={"survey_interval_m": DEFAULT_SURVEY_INTERVAL_M})
    return Twin(sc.model_copy(update={"operation": op})).run()
