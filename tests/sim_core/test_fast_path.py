"""The loop's compiled path (the plant's Euler step and the EKF step in numba kernels generated
from the model) and its pure path (`model.derivative`, the EKF's CasADi function) give the same
run: per-tick state to 1e-9 over a whole S3 run with full noise, the same scores; without the
compiler the pure path runs and the summary says so."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sim_core import kernels
from sim_core.twin import Twin
from tests.conftest import _load


def test_fast_and_pure_loop_agree_per_tick(monkeypatch):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    monkeypatch.setenv(kernels.JIT_ENV, "1")
    fast = Twin(_load("s3-competition-noisy"), seed=4)
    monkeypatch.setenv(kernels.JIT_ENV, "0")
    pure = Twin(_load("s3-competition-noisy"), seed=4)
    assert (fast.source.plant.kernel, fast.estimator.kernel) == ("numba", "numba")
    assert (pure.source.plant.kernel, pure.estimator.kernel) == ("python", "casadi")
    n = 0
    while not (fast.done or pure.done):
        fast.step()
        pure.step()
        n += 1
        assert fast.supervisor.mode == pure.supervisor.mode
        np.testing.assert_allclose(fast.source.plant.x, pure.source.plant.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.estimator.ekf.x, pure.estimator.ekf.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.estimator.ekf.P, pure.estimator.ekf.P, rtol=0, atol=1e-9)
    assert fast.done and pure.done and n > 5000


def test_fast_and_pure_runs_have_the_same_scores(monkeypatch):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    monkeypatch.setenv(kernels.JIT_ENV, "1")
    sf = Twin(_load("s3-competition-noisy"), seed=5).run(headless=True).summary
    monkeypatch.setenv(kernels.JIT_ENV, "0")
    sp = Twin(_load("s3-competition-noisy"), seed=5).run(headless=True).summary
    assert (sf["plant_kernel"], sf["estimator_kernel"], sf["imu_kernel"]) == ("numba",) * 3
    assert (sp["plant_kernel"], sp["estimator_kernel"], sp["imu_kernel"]) == (
        "python",
        "casadi",
        "python",
    )
    for key in ("score_actual", "score_estimated", "target_errors_actual", "transitions"):
        assert sf[key] == sp[key], key


def test_pure_path_runs_and_is_reported_when_numba_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    tw = Twin(_load("s1-simple"))
    for _ in range(50):
        tw.step()
    assert (tw.source.plant.kernel, tw.estimator.kernel) == ("python", "casadi")
    assert (tw.info.plant_kernel, tw.info.estimator_kernel) == ("python", "casadi")
    assert tw.info.imu_kernel == tw.source.imu.kernel == "python"
