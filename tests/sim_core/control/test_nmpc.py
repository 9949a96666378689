"""NMPC: S1 noise-free, S3 with full noise + NMPC path over five seeds (thesis best 0.0411 m),
solve records in the Frames, fallback on a failed solve."""

from __future__ import annotations

import statistics

import pytest

from sim_core.config import load_scenario, scenario_from_dict
from sim_core.twin import Twin
from tests.conftest import SCENARIOS


def test_nmpc_s1_noise_free():
    sc = load_scenario(SCENARIOS / "s1-simple.yaml")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"kind": "nmpc"})})
    res = Twin(sc).run()
    s = res.summary
    assert s["finished"]
    assert s["score_actual"] <= 0.01
    # a solve's tick: converged, or its iterations done (the real-time iteration takes one)
    solved = [r for r in res.rows if r["ctrl_status"] in ("solved", "max_iter")]
    assert solved and all(r["solve_time_s"] > 0 for r in solved)


def test_nmpc_failure_falls_back():
    d = {
        "targets": [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]],
        "controller": {"kind": "nmpc", "mpc": {"nlp_solver": "sqp"}},
        # by depth: at a fixed time the rig may be surveying (no solves then)
        "events": [{"action": "solver_failure", "at_depth_m": 0.3, "duration_s": 10.0}],
    }
    s = Twin(scenario_from_dict(d)).run().summary
    assert s["finished"]
    assert s["fallbacks"] >= 9


@pytest.mark.slow
def test_nmpc_with_nmpc_path_s3_noisy_beats_thesis_best():
    sc = load_scenario(SCENARIOS / "s3-noisy-nmpc-nmpc.yaml")
    scores = [Twin(sc, seed=seed).run().summary["score_actual"] for seed in range(1, 6)]
    assert statistics.median(scores) <= 0.0411, scores


S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.20, 0.05, 0.8]]


def _nmpc(store, **mpc):
    from sim_core.control.nmpc import NMPC
    from sim_core.control.simple import SimpleOperations

    sc = scenario_from_dict({"targets": S3, "controller": {"kind": "nmpc", "mpc": mpc}})
    return NMPC(sc, store, SimpleOperations(sc, store.params))


def _step_data(c):
    import numpy as np

    from sim_core.control.mpc_common import StepData, step_lengths

    x0 = np.array([0.32, 0.004, -0.003, 0.4, 0.06, 0.01, 29.0])
    rop = c.params.rop_m_s
    dist = np.cumsum(step_lengths(c.cfg)) * rop
    t = np.array([np.cos(0.1), 0.0, np.sin(0.1)])
    return StepData(
        x0=x0,
        u_prev=np.array([2.0, 0.7, 0.5]),
        refs=x0[0:3] + dist[:, None] * t,
        aim=x0[0:3] + 0.05 * t,
        target=np.array([0.5, 0.0, 0.07]),
        phi_r=0.5,
        theta_r=0.1,
        psi_r=0.0,
        wob_ref=30.0,
        aim_dist_m=0.03,
        target_on=1.0,
        rop=rop,
        f_ref=0.4,
    )


def _params(bent=None):
    from sim_core.model import ModelParams, ParamStore

    sc = scenario_from_dict({"targets": S3})
    return ParamStore(ModelParams.from_scenario(sc, bent_angle_deg=bent))


def _first_step(c, data):
    """The first SQP iteration's step and largest multiplier from the cold initial guess."""
    w = c._initial_guess(data)
    qp_step, _ = c._prepare(data.vector())
    step = qp_step(w)
    return step[0].copy(), step[4]


@pytest.mark.parametrize("solver", ["daqp", "qpoases", "qrqp"])
def test_condensed_qp_gives_the_sparse_qp_step(solver):
    import numpy as np

    sparse = _nmpc(_params(), nmpc_qp="sparse")
    cond = _nmpc(_params(), nmpc_qp="condensed", nmpc_qp_solver=solver)
    data = _step_data(sparse)
    dw_s, lam_s = _first_step(sparse, data)
    dw_c, lam_c = _first_step(cond, data)
    assert np.max(np.abs(dw_s)) > 1e-3  # a real step, with the band or bounds active or not
    np.testing.assert_allclose(dw_c, dw_s, rtol=0, atol=1e-7 * np.max(np.abs(dw_s)))
    assert lam_c == pytest.approx(lam_s, rel=1e-6)


def test_bent_angle_change_reaches_the_nmpc_without_a_rebuild():
    import numpy as np

    from sim_core.model import ModelParams

    store = _params()
    c = _nmpc(store)
    fn = c.sqp_data.fn
    data = _step_data(c)
    before, _ = _first_step(c, data)
    new = ModelParams.from_scenario(scenario_from_dict({"targets": S3}), bent_angle_deg=2.5)
    store.set(new)
    after, _ = _first_step(c, data)
    assert c.sqp_data.fn is fn  # the same Function: the parameters are its input
    fresh, _ = _first_step(_nmpc(_params(2.5)), data)  # built for 2.5° from the start
    np.testing.assert_allclose(after, fresh, rtol=0, atol=1e-12)
    assert np.max(np.abs(after - before)) > 1e-6


def test_shift_matrix_moves_each_node_one_sample_time_on():
    import numpy as np

    from sim_core.control.nmpc import shift_matrix

    hs = [1.0, 1.0, 1.0, 15.0, 15.0]
    t = np.cumsum(hs)
    m = shift_matrix(hs, 1.0)
    # a trajectory linear in time comes back at t + Ts exactly, beyond the last node too
    np.testing.assert_allclose(m @ (3.0 + 2.0 * t), 3.0 + 2.0 * (t + 1.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m[:2], np.eye(5)[1:3])  # on the Ts grid: the next node
    assert shift_matrix([1.0], 1.0).tolist() == [[1.0]]


def test_shifted_guess_drops_whole_turns_of_the_tool_face():
    import math

    import numpy as np

    from sim_core.control.mpc_common import NU
    from sim_core.model import N_STATES
    from sim_core.units import RPM_TO_RAD_S

    c = _nmpc(_params())
    n, nc, iu = c.n, c.c, c.iu
    w = np.zeros(c.nw)
    X = w[: N_STATES * n].reshape(n, N_STATES)
    U = w[iu : iu + NU * nc].reshape(nc, NU)
    U[:, 0] = [2.0, -57.0, 1.0, 3.0, 4.0][:nc]  # the second move turns −0.95 of a turn
    X[:, 3] = 0.4 + np.cumsum(U[:, 0] * RPM_TO_RAD_S * c.cfg.ts_s)[c._move_of_node]
    c.w = w
    two_pi = 2.0 * math.pi
    g = c._shifted_guess(0.4 + 2.0 * RPM_TO_RAD_S + 3 * two_pi)  # the estimate three turns on
    gu = g[iu : iu + NU * nc].reshape(nc, NU)
    gx = g[: N_STATES * n].reshape(n, N_STATES)
    np.testing.assert_allclose(gu[:, 0], [-57.0 + 60.0, 1.0, 3.0, 4.0, 0.0][:nc], atol=1e-12)
    # each node's tool face is the estimate's plus the moves up to it (the last holds it)
    phi = 0.4 + 2.0 * RPM_TO_RAD_S + 3 * two_pi
    want = phi + np.cumsum(gu[:, 0] * RPM_TO_RAD_S * c.cfg.ts_s)[c._move_of_node]
    np.testing.assert_allclose(gx[:nc, 3], want[:nc], rtol=0, atol=1e-12)
    np.testing.assert_allclose(gx[nc:, 3], want[nc - 1], rtol=0, atol=1e-12)
