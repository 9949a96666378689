"""Hit probability: the disc integral of a 2-D Gaussian, the forecast crossing, calibration tools."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_core.hit_probability import (
    ProcessNoise,
    brier_score,
    forecast_crossing,
    plane_basis,
    probability_within,
    reliability_table,
    target_hit,
)
from sim_core.telemetry import sym3_matrix


@pytest.mark.parametrize("sigma", [1e-4, 2e-3, 0.05])
def test_centred_isotropic_gaussian_has_the_rayleigh_closed_form(sigma):
    r = 0.01
    want = 1.0 - math.exp(-(r**2) / (2.0 * sigma**2))
    got = probability_within(np.zeros(2), np.eye(2) * sigma**2, r)
    assert got == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize(
    ("mean", "cov"),
    [
        ([0.006, -0.002], [[4e-5, 1.5e-5], [1.5e-5, 1e-5]]),
        ([0.0, 0.012], [[1e-6, 0.0], [0.0, 9e-5]]),
        ([0.02, 0.0], [[2e-4, 0.0], [0.0, 2e-4]]),
    ],
)
def test_offset_anisotropic_gaussian_matches_monte_carlo(mean, cov):
    rng = np.random.default_rng(7)
    x = rng.multivariate_normal(mean, cov, size=400_000)
    mc = float(np.mean(np.linalg.norm(x, axis=1) <= 0.01))
    assert probability_within(np.array(mean), np.array(cov), 0.01) == pytest.approx(mc, abs=3e-3)


def test_a_sharp_estimate_is_certain_inside_and_outside():
    tiny = np.eye(2) * 1e-14
    assert probability_within(np.array([0.004, 0.0]), tiny, 0.005) == pytest.approx(1.0)
    assert probability_within(np.array([0.006, 0.0]), tiny, 0.005) == pytest.approx(0.0)
    assert probability_within(np.zeros(2), tiny, 0.0) == 0.0


def test_plane_basis_is_orthonormal_and_normal_to_the_direction():
    for t in ([0, 0, 1.0], [1.0, 0, 0], [0.3, -0.2, 0.9]):
        b = plane_basis(np.array(t))
        tu = np.array(t) / np.linalg.norm(t)
        np.testing.assert_allclose(b @ b.T, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(b @ tu, 0.0, atol=1e-12)


def test_forecast_straight_ahead_carries_position_and_direction_errors():
    p = np.zeros(3)
    t = np.array([0.0, 0.0, 1.0])
    target = np.array([0.0, 0.0, 0.3])
    cov = np.zeros((6, 6))
    cov[0:3, 0:3] = np.eye(3) * 1e-6
    cov[3:6, 3:6] = np.diag([1e-4, 4e-4, 0.0])
    c = forecast_crossing(0, p, t, cov, target, 0.75, ProcessNoise())
    assert c.arc_length_m == pytest.approx(0.3, rel=1e-6)
    np.testing.assert_allclose(c.offset_2d, 0.0, atol=1e-9)
    # across-hole variances: position 1e-6 plus (0.3 m)²·direction variance
    got = sorted(np.linalg.eigvalsh(c.cov_2d))
    np.testing.assert_allclose(got, [1e-6 + 0.09 * 1e-4, 1e-6 + 0.09 * 4e-4], rtol=1e-6)


def test_forecast_adds_process_noise_over_the_time_to_the_target():
    t = np.array([0.0, 0.0, 1.0])
    noise = ProcessNoise(w_pos_m2_s=1e-8, w_angle_rad2_s=1e-8, rop_m_s=1e-3)
    c = forecast_crossing(0, np.zeros(3), t, np.zeros((6, 6)), np.array([0, 0, 0.3]), 0.75, noise)
    time_s = 300.0
    want = 1e-8 * time_s + 1e-8 * 1e-6 * time_s**3 / 3.0
    np.testing.assert_allclose(np.linalg.eigvalsh(c.cov_2d), [want, want], rtol=1e-6)


def test_forecast_follows_the_arc_to_a_reachable_target_and_stops_short_of_an_unreachable_one():
    t = np.array([0.0, 0.0, 1.0])
    zero = np.zeros((6, 6))
    reach = forecast_crossing(
        0, np.zeros(3), t, zero, np.array([0.01, 0, 0.2]), 0.75, ProcessNoise()
    )
    assert reach.miss_m < 1e-6
    far = forecast_crossing(0, np.zeros(3), t, zero, np.array([0.05, 0, 0.2]), 0.3, ProcessNoise())
    # the best arc at κ = 0.3 rad/m: the miss is the distance from the target to that circle
    centre = np.array([1 / 0.3, 0.0, 0.0])
    want = abs(np.linalg.norm(np.array([0.05, 0, 0.2]) - centre) - 1 / 0.3)
    assert far.miss_m == pytest.approx(want, rel=1e-4)


def test_calibration_tools():
    p = np.array([0.05, 0.15, 0.9, 0.95, 0.5])
    o = np.array([0, 0, 1, 1, 1])
    assert brier_score(p, o) == pytest.approx(np.mean((p - o) ** 2))
    rows = reliability_table(p, o, bins=5)
    assert [r["count"] for r in rows] == [2, 0, 1, 0, 2]
    assert rows[0]["mean_predicted"] == pytest.approx(0.10)
    assert rows[4]["observed"] == pytest.approx(1.0)
    assert math.isnan(rows[1]["observed"])


def test_ball_probability_of_a_centred_isotropic_gaussian_is_chi_square_3():
    from scipy.stats import chi2

    from sim_core.hit_probability import probability_within_ball

    for sigma in (2e-3, 1e-2):
        got = probability_within_ball(np.zeros(3), np.eye(3) * sigma**2, 0.01)
        assert got == pytest.approx(chi2.cdf((0.01 / sigma) ** 2, 3), abs=3e-3)


def test_a_target_beyond_the_wells_end_is_missed_by_the_end_point():
    t = np.array([0.0, 0.0, 1.0])
    cov = np.zeros((6, 6))
    cov[0:3, 0:3] = np.eye(3) * 1e-8
    target = np.array([0.004, 0.0, 0.30])
    c = forecast_crossing(0, np.zeros(3), t, cov, target, 0.0, ProcessNoise(), end_tvd_m=0.29)
    assert c.arc_length_m == pytest.approx(0.29, rel=1e-6)
    assert c.miss_m == pytest.approx(np.hypot(0.004, 0.01), rel=1e-6)  # 3-D, end point
    assert c.probability(0.0100) == pytest.approx(0.0, abs=1e-3)
    assert c.probability(0.0116) == pytest.approx(1.0, abs=1e-3)
    # a well that goes on passes it at 4 mm
    on = forecast_crossing(0, np.zeros(3), t, cov, target, 0.0, ProcessNoise(), end_tvd_m=0.4)
    assert on.miss_m == pytest.approx(0.004, rel=1e-6)


def test_target_hit_carries_the_crossing_and_its_covariance_in_the_target_plane():
    p = np.zeros(3)
    t = np.array([0.6, 0.0, 0.8])  # an inclined hole, target off to the side
    target = np.array([0.25, 0.03, 0.35])
    cov = np.zeros((6, 6))
    cov[0:3, 0:3] = np.diag([1e-6, 2e-6, 3e-6])
    cov[3:6, 3:6] = np.diag([1e-4, 4e-4, 2e-4])
    noise = ProcessNoise(w_pos_m2_s=1e-8, w_angle_rad2_s=1e-8, rop_m_s=1e-3)
    c = forecast_crossing(0, p, t, cov, target, 0.75, noise)
    h = target_hit(0, p, t, cov, target, 0.75, noise, (0.019, 0.01))
    np.testing.assert_allclose(h.crossing_i, c.point_i)
    m = sym3_matrix(h.crossing_cov_i)
    n = c.normal_i / np.linalg.norm(c.normal_i)
    assert abs(float(n @ m @ n)) < 1e-12 * np.trace(m)  # nothing along the hole
    assert math.sqrt(np.trace(m)) == pytest.approx(h.sigma_m, rel=1e-9)
    np.testing.assert_allclose(
        sorted(np.linalg.eigvalsh(m))[1:], sorted(np.linalg.eigvalsh(c.cov_2d))
    )
    d = h.as_dict()
    assert d["crossing_i"] == list(h.crossing_i) and len(d["crossing_cov_i"]) == 6


def test_the_committed_ball_points_are_what_scipy_draws():
    from pathlib import Path

    from sim_core import hit_probability
    from sim_core.hit_probability import ball_points, ball_points_source, draw_ball_points

    committed = Path(hit_probability.__file__).with_name("_ball_points.py").read_text()
    assert committed == ball_points_source()
    pts, drawn = ball_points(), draw_ball_points()
    assert pts.shape == drawn.shape == (4096, 3) and pts.dtype == drawn.dtype
    assert pts.tobytes() == drawn.tobytes()  # bit for bit
    assert not pts.flags.writeable  # one copy for every forecast: not to be changed
