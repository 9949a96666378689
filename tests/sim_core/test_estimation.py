"""EKF (SPEC §8): Jacobians from the one model, tracking, bias states, depth from the encoder."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from sim_core.config import EstimatorConfig, NoiseConfig, Scenario
from sim_core.consistency import run_grades
from sim_core.estimation import (
    N_STATES,
    DepthTracker,
    EKFEstimator,
    Estimate,
    _functions,
    noise_model,
    param_vector,
)
from sim_core.model import ModelParams, ParamStore, derivative
from sim_core.sensors import Measurement, gravity_tilt_angles
from sim_core.sym3 import sym3_parts
from sim_core.twin import Twin
from tests.conftest import run_scenario

S3 = [[0, 0, 0.2], [0.07, 0, 0.5], [0.2, 0.05, 0.8]]
PARAMS = ModelParams.from_scenario(Scenario(targets=S3))
NOISY = NoiseConfig(
    acc_bias=0.05, acc_noise=0.01, mag_bias=0.05, mag_noise=0.01, w_omega=1e-8, w_pos=1e-8
)


def test_ekf_jacobians_match_finite_differences_of_the_model():
    fn = _functions("model", 0.1)
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 0.05, 3), rng.normal(0, 0.4, 3), rng.normal(0, 0.03, 4)])
    td, rop, wob = 3.0, 1.1e-3, 36.0
    pv = param_vector(PARAMS)

    def step(xv):
        x7 = np.concatenate([xv[0:6], [wob]])
        out = xv.copy()
        out[0:6] = xv[0:6] + 0.1 * derivative(x7, np.array([td, 0.0]), PARAMS, rop)[0:6]
        return out

    def meas(xv):
        th, ps = gravity_tilt_angles(xv[3], xv[4], xv[5], (xv[6], xv[7], xv[8]))
        return np.array([xv[3] + xv[9], th, ps])

    x_next, fx, h, hx = (a.copy() for a in fn(x, td, rop, wob, pv))
    np.testing.assert_allclose(x_next, step(x), atol=1e-14)
    np.testing.assert_allclose(h, meas(x_next), atol=1e-12)
    eps = 1e-7
    fd_f = np.column_stack(
        [(step(x + eps * e) - step(x - eps * e)) / (2 * eps) for e in np.eye(N_STATES)]
    )
    fd_h = np.column_stack(
        [(meas(x_next + eps * e) - meas(x_next - eps * e)) / (2 * eps) for e in np.eye(N_STATES)]
    )
    np.testing.assert_allclose(fx, fd_f, atol=1e-7)
    np.testing.assert_allclose(hx, fd_h, atol=1e-7)


def test_a_bent_angle_change_reaches_the_filter_without_a_rebuild():
    store = ParamStore(PARAMS)
    est = EKFEstimator(EstimatorConfig(), store, 0.1, 10.0, NOISY)
    other = ModelParams.from_scenario(Scenario(targets=S3), bent_angle_deg=8.0)
    fresh = EKFEstimator(EstimatorConfig(), other, 0.1, 10.0, NOISY)
    built = (est._fn, est._fn.fn, est._model_fn)
    store.set(other)
    m = Measurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 30.0, 0.2, 0.01, 0.0)
    for k in range(50):  # sliding at a fixed tool face: the build comes from the bent angle
        m.t_s, m.hm_pos_m = 0.1 * k, 0.03 + 1e-4 * k
        a, b = est.step(m), fresh.step(m)
    np.testing.assert_allclose(a.x, b.x, atol=1e-15)
    assert (est._fn, est._fn.fn, est._model_fn) == built  # nothing was rebuilt


@pytest.mark.parametrize(
    ("backend", "fast"), [("casadi", True), ("casadi", False), ("filterpy", False)]
)
def test_an_estimate_stays_as_it_was_taken(backend, fast):
    """An estimate views the filter's arrays (no copies): the steps after it, a predict-only
    step and a survey station replace the filter's mean and covariance, never write into them."""
    est = EKFEstimator(EstimatorConfig(backend=backend), PARAMS, 0.1, 10.0, NOISY, fast=fast)
    m = Measurement(0.0, 0.03, 0.0, 30.0, 0.0, 0.0, 30.0, 0.2, 0.01, 0.0)
    first = est.step(m)
    kept = {k: np.array(getattr(first, k)) for k in ("x", "bias", "p_diag", "p", "acc_bias")}
    for k in range(20):
        m.t_s, m.hm_pos_m, m.imu_phi = 0.1 * k, 0.03 + 1e-4 * k, 0.2 + 0.01 * k
        est.step(m, update=k % 3 != 0)
    est.station_update(np.array([0.3, 0.02, 0.01]), 50)
    for k, v in kept.items():
        np.testing.assert_array_equal(getattr(first, k), v, err_msg=k)
    assert not np.array_equal(est.estimate().p, kept["p"])


def test_two_filters_on_two_threads_do_not_share_buffers():
    """Each filter calls its CasADi function through its own buffers (twins on threads)."""
    m = Measurement(0.0, 0.03, 0.0, 30.0, 0.0, 0.0, 30.0, 0.2, 0.01, 0.0)
    want = EKFEstimator(EstimatorConfig(), PARAMS, 0.1, 10.0, NOISY)
    ref = [want.step(m).x.copy() for _ in range(300)]
    out: dict[int, list] = {}

    def run(k: int) -> None:
        est = EKFEstimator(EstimatorConfig(), PARAMS, 0.1, 10.0, NOISY)
        out[k] = [est.step(m).x.copy() for _ in range(300)]

    threads = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        np.testing.assert_array_equal(np.array(out[k]), np.array(ref))


def test_noise_model_follows_the_scenario():
    nm = noise_model(EstimatorConfig(), NOISY, 0.1)
    assert nm.p0[6:9] == pytest.approx([0.05**2] * 3)  # accelerometer bias prior
    assert nm.p0[9] == pytest.approx(0.05**2)  # roll bias prior
    assert nm.q_drilling[0:6] == pytest.approx([1e-9 + 1e-13] * 6)  # w·dt (+ floor)
    assert nm.q_idle[0:6] == pytest.approx([1e-13] * 6)
    assert nm.q_drilling[6:] == pytest.approx([0.0] * 4)  # constant biases
    assert nm.r == pytest.approx([0.01**2 + 1e-8, 1e-8, 0.01**2])
    clean = noise_model(EstimatorConfig(), NoiseConfig(), 0.1)
    assert clean.p0[6:] == pytest.approx([0.0] * 4)  # no bias in the scenario: states stay 0
    manual = noise_model(EstimatorConfig(tuning="manual"), NOISY, 0.1)
    assert manual.p0[0:6] == pytest.approx([0.003] * 6) and manual.p0[6] == 0.0


def test_depth_tracker_reads_md_from_encoder_and_load_cell():
    d = DepthTracker(1000.0, 10.0)

    def m(pos, wob):
        return Measurement(0.0, pos, 0.0, 0.0, 0.0, 0.0, wob, 0.0, 0.0, 0.0)

    d.update(m(0.05, 30.0), 0.1)  # on bottom: md = 0.05 − 30/1000 = 0.02
    assert d.md == pytest.approx(0.02)
    inc, _, bit_md, on_bottom = d.update(m(0.0501, 30.0), 0.1)
    assert inc == pytest.approx(1e-4) and on_bottom and bit_md == pytest.approx(0.0201)
    # in contact below the on-bottom WOB (the WOB builds after a survey): still counted
    inc, _, _, on_bottom = d.update(m(0.0254, 5.0), 0.1)
    assert inc == pytest.approx(3e-4) and not on_bottom  # 0.0254 − 5/1000 − 0.0201
    inc, _, _, on_bottom = d.update(m(0.0, 0.0), 0.1)  # picked up: the hole stays as deep
    assert inc == 0.0 and not on_bottom and d.md == pytest.approx(0.0204)


def test_noise_free_estimate_follows_the_truth():
    res = run_scenario("s1-simple")
    err = np.linalg.norm(res.true_path_i - res.est_path_i, axis=1)
    assert err.max() < 2e-3  # m: only the dead-reckoning of the MD differs


def test_bias_states_learn_the_accelerometer_bias_while_rotating(scenario):
    sc = scenario("s3-competition-noisy")
    assert sc.noise.acc_bias == 0.05
    tw = Twin(sc)
    while tw.supervisor.mode.value != "ORIENT_BIT":
        f = tw.step()
    # the body-frame bias is (0.05, 0.05, 0.05); the rotating pilot hole makes b_y, b_z observable
    np.testing.assert_allclose(f.est_bias, [0.05, 0.05], atol=0.008)


def test_without_bias_states_the_attitude_is_wrong_and_the_well_worse(scenario):
    sc = scenario("s3-competition-noisy")
    a = run_scenario("s3-competition-noisy")
    sc2 = sc.model_copy(
        update={"estimator": sc.estimator.model_copy(update={"estimate_bias": False})}
    )
    b = Twin(sc2).run()
    ga, gb = run_grades(a.frames), run_grades(b.frames)
    # the unmodelled 0.05 g bias tilts the estimated BHA far outside its covariance
    assert ga["nees_inc"] < 10.0 < 100.0 < gb["nees_inc"]
    assert b.summary["score_actual"] > a.summary["score_actual"]


def test_casadi_backend_agrees_with_filterpy(scenario):
    """Cross-implementation check: the one-function CasADi EKF step and filterpy's EKF."""
    sc = scenario("s3-competition-noisy")
    runs = {}
    for backend in ("filterpy", "casadi"):
        s2 = sc.model_copy(
            update={"estimator": sc.estimator.model_copy(update={"backend": backend})}
        )
        tw = Twin(s2)
        frames = [tw.step() for _ in range(3000)]  # through the pilot hole and the kick-off
        runs[backend] = np.array(
            [np.concatenate([f.est_pos_i, f.est_euler, f.est_bias]) for f in frames]
        )
    np.testing.assert_allclose(runs["casadi"], runs["filterpy"], atol=1e-9)


def test_the_covariance_parts_are_those_of_the_matrices():
    """`pos_cov_i_parts` and `euler_cov_parts` (the Frame's) are `sym3_parts` of `pos_cov_i`
    and of the attitude block, bit for bit, with and without the full covariance."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(10, 10))
    p = np.asfortranarray(a @ a.T)  # the filter's covariance is Fortran-ordered
    p[0, 1] += 1e-3  # not exactly symmetric either
    full = Estimate(np.zeros(6), 0.0, np.zeros(2), p.diagonal(), 0.0, 0.0, 0.0, False, p=p)
    diag = Estimate(np.zeros(6), 0.0, np.zeros(2), p.diagonal(), 0.0, 0.0, 0.0, False)
    for est in (full, diag):
        assert est.pos_cov_i_parts.tobytes() == sym3_parts(est.pos_cov_i).tobytes()
    assert full.euler_cov_parts.tobytes() == sym3_parts(p[3:6, 3:6]).tobytes()
    assert diag.euler_cov_parts is None
