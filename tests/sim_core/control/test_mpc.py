"""Linear MPC: linearisation against finite differences, S1 noise-free, S3 with full noise over
five seeds (thesis MPC + spline 0.0593 m), and the fallback to the directional PID."""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from sim_core.averaged_model import averaged_derivative, rk4_step
from sim_core.config import load_scenario, scenario_from_dict
from sim_core.control.mpc import LinearMPC
from sim_core.control.simple import SimpleOperations
from sim_core.model import ModelParams, derivative
from sim_core.twin import Twin
from tests.conftest import SCENARIOS

S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.20, 0.05, 0.8]]


def _controller(kind: str = "mpc") -> LinearMPC:
    sc = scenario_from_dict({"targets": S3, "controller": {"kind": kind}})
    p = ModelParams.from_scenario(sc)
    return LinearMPC(sc, p, SimpleOperations(sc, p))


def test_averaged_model_is_the_model_when_sliding():
    sc = scenario_from_dict({"targets": S3})
    p = ModelParams.from_scenario(sc)
    x = np.array([0.3, 0.01, -0.02, 0.4, 0.1, 0.05, 31.0])
    a = averaged_derivative(x, [3.0, 0.7, 1.0], p, p.rop_m_s)
    b = derivative(x, [3.0, 0.7], p, p.rop_m_s)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("f", [0.2, 0.6, 1.0])
def test_linearisation_matches_finite_differences(f):
    c = _controller()
    p = c.params
    x = np.array([0.3, 0.01, -0.02, 0.4, 0.1, 0.05, 31.0])
    u = np.array([5.0, 0.7, f])
    xn, A, B = c.linearisation(x, u, p.rop_m_s, 1.0)
    np.testing.assert_allclose(xn, rk4_step(x, u, p, p.rop_m_s, 1.0, c.cfg.substeps), atol=1e-12)
    for j in range(7):
        h = 1e-6 * max(1.0, abs(x[j]))
        e = np.zeros(7)
        e[j] = h
        fd = rk4_step(x + e, u, p, p.rop_m_s, 1.0, 4) - rk4_step(x - e, u, p, p.rop_m_s, 1.0, 4)
        np.testing.assert_allclose(A[:, j], fd / (2 * h), rtol=1e-5, atol=1e-8)
    for j in range(3):
        h = 1e-6 * max(1.0, abs(u[j]))
        e = np.zeros(3)
        e[j] = h
        fd = rk4_step(x, u + e, p, p.rop_m_s, 1.0, 4) - rk4_step(x, u - e, p, p.rop_m_s, 1.0, 4)
        np.testing.assert_allclose(B[:, j], fd / (2 * h), rtol=1e-5, atol=1e-9)


def _run(sc, seed=None) -> dict:
    return Twin(sc, seed=seed).run().summary


def test_mpc_s1_noise_free():
    sc = load_scenario(SCENARIOS / "s1-simple.yaml")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"kind": "mpc"})})
    s = _run(sc)
    assert s["finished"]
    assert s["score_actual"] <= 0.01


def test_injected_solver_failure_falls_back_and_finishes():
    d = {
        "targets": [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]],
        "controller": {"kind": "mpc"},
        "events": [{"action": "solver_failure", "at_depth_m": 0.3, "duration_s": 20.0}],
    }
    tw = Twin(scenario_from_dict(d))
    res = tw.run()
    s = res.summary
    assert s["finished"]
    assert 15 <= s["fallbacks"] <= 25  # one per Ts of the 20 s failure
    statuses = {r["ctrl_status"] for r in res.rows}
    assert "fallback:injected_failure" in statuses


@pytest.mark.slow
def test_mpc_spline_s3_noisy_beats_thesis():
    sc = load_scenario(SCENARIOS / "s3-noisy-mpc-spline.yaml")
    scores = [_run(sc, seed)["score_actual"] for seed in range(1, 6)]
    assert statistics.median(scores) <= 0.0593, scores


def test_bent_angle_change_reaches_the_mpc_without_a_rebuild():
    from sim_core.model import ParamStore

    sc = scenario_from_dict({"targets": S3, "controller": {"kind": "mpc"}})
    store = ParamStore(ModelParams.from_scenario(sc))
    c = LinearMPC(sc, store, SimpleOperations(sc, store.params))
    fn = c.qp_data.fn
    x = np.array([0.3, 0.01, -0.02, 0.4, 0.1, 0.05, 31.0])
    u = np.array([5.0, 0.7, 0.6])
    before = c.linearisation(x, u, 1e-3, 1.0)
    new = ModelParams.from_scenario(sc, bent_angle_deg=2.5)
    store.set(new)
    after = c.linearisation(x, u, 1e-3, 1.0)
    assert c.qp_data.fn is fn
    np.testing.assert_allclose(after[0], rk4_step(x, u, new, 1e-3, 1.0, c.cfg.substeps), atol=1e-12)
    assert np.max(np.abs(after[0] - before[0])) > 1e-6


def _commands(frames) -> list[tuple]:
    """What the controller decided at each tick (the solve times aside: wall-clock)."""
    return [
        (f.cmd_td_rpm, f.cmd_hm_rpm, f.slide_fraction, f.phi_ref, f.ctrl_status) for f in frames
    ]


def test_controllers_of_one_configuration_share_the_built_functions_not_their_state():
    from sim_core.control import mpc

    sc = scenario_from_dict({"targets": S3, "controller": {"kind": "mpc"}})
    mpc._SYMBOLIC.clear()
    solo = Twin(sc, seed=4)  # built afresh
    want = [solo.step() for _ in range(2500)]
    a, b = Twin(sc, seed=4), Twin(sc, seed=4)  # from the cache, stepped in turn
    assert a.directional.qp_data.fn is solo.directional.qp_data.fn is b.directional.qp_data.fn
    assert a.directional.model is b.directional.model
    assert a.directional.qp_data is not b.directional.qp_data  # buffers of their own
    got_a, got_b = [], []
    for _ in range(2500):
        got_a.append(a.step())
        got_b.append(b.step())
    assert sum(f.mode == "DIRECTIONAL_DRILLING" for f in want) > 500  # the MPC has steered
    assert _commands(got_a) == _commands(want)
    assert _commands(got_b) == _commands(want)
    other = sc.controller.mpc.model_copy(update={"prediction_horizon": 12})
    other_sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"mpc": other})})
    assert Twin(other_sc).directional.qp_data.fn is not a.directional.qp_data.fn
