"""The plant's compiled Euler step and its pure path (`model.derivative`) give the same run:
per-tick truth to 1e-9, the same scores; without the compiler the pure path runs."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sim_core import kernels
from sim_core.twin import Twin
from tests.conftest import _load

TRUTH = [
    "truth_pos_i_x",
    "truth_pos_i_y",
    "truth_pos_i_z",
    "truth_euler_phi",
    "truth_euler_theta",
    "truth_euler_psi",
    "truth_wob_n",
    "truth_rop_m_s",
    "truth_p_hm_m",
    "truth_l_drilled_m",
]


def _run(monkeypatch, jit: bool):
    monkeypatch.setenv(kernels.JIT_ENV, "1" if jit else "0")
    tw = Twin(_load("s1-simple-noisy"), seed=2)
    res = tw.run()
    return tw, np.array([[r[k] for k in TRUTH] for r in res.rows]), res.summary


def test_fast_and_pure_plant_agree_per_tick(monkeypatch):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    fast, xf, sf = _run(monkeypatch, jit=True)
    pure, xp, sp = _run(monkeypatch, jit=False)
    assert fast.source.plant.kernel == "numba"
    assert pure.source.plant.kernel == "python"
    assert xf.shape == xp.shape and len(xf) > 1000
    np.testing.assert_allclose(xf, xp, rtol=0.0, atol=1e-9)
    assert sf["score_actual"] == sp["score_actual"]
    assert sf["score_estimated"] == sp["score_estimated"]
    assert sf["transitions"] == sp["transitions"]


def test_pure_path_runs_when_numba_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    tw = Twin(_load("s1-simple"))
    for _ in range(50):
        tw.step()
    assert tw.source.plant.kernel == "python"
