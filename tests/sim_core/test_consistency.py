"""Self-grading pieces: NEES, its χ² band, graded hit calls."""

from __future__ import annotations

import numpy as np
import pytest

from sim_core.consistency import graded_hits, nees, nees_band, self_grade


def test_nees_is_the_mahalanobis_square():
    cov = np.diag([4.0, 1.0, 0.25])
    assert nees(np.array([2.0, 1.0, 0.5]), cov) == pytest.approx(3.0)


def test_band_for_twenty_runs_of_three_dof():
    lo, hi = nees_band(3, 20)
    assert lo == pytest.approx(2.0241, abs=1e-3)  # χ²_0.025(60)/20
    assert hi == pytest.approx(4.1649, abs=1e-3)  # χ²_0.975(60)/20


def test_consistent_gaussian_errors_land_inside_the_band_most_of_the_time():
    rng = np.random.default_rng(1)
    cov = np.array([[4e-6, 1e-6, 0], [1e-6, 2e-6, 0], [0, 0, 1e-6]])
    lo, hi = nees_band(3, 20)
    inside = 0
    for _ in range(400):
        e = rng.multivariate_normal(np.zeros(3), cov, size=20)
        inside += lo <= np.mean([nees(x, cov) for x in e]) <= hi
    assert 0.92 <= inside / 400 <= 0.98
    # an overconfident filter (errors twice its σ) is caught
    e = rng.multivariate_normal(np.zeros(3), 4 * cov, size=20)
    assert np.mean([nees(x, cov) for x in e]) > hi


def test_hit_calls_are_graded_against_the_true_miss():
    hits = [
        {"index": 0, "probability": 0.9, "probability_user": 0.7},
        {"index": 2, "probability": 0.2, "probability_user": 0.1},
    ]
    out = graded_hits(hits, [0.004, 0.5, 0.015], (0.019, 0.01))
    assert [(h["hit"], h["hit_user"]) for h in out] == [(True, True), (True, False)]
    g = self_grade(
        np.zeros(3), np.eye(3) * 1e-6, np.array([1e-3, 0, 0]), hits, [0.0] * 3, (0.1, 0.1)
    )
    assert g["bit_position_nees"] == pytest.approx(1.0)
    assert g["bit_position_error_m"] == pytest.approx(1e-3)


@pytest.mark.parametrize("dof", [1, 2, 3, 6, 60])
@pytest.mark.parametrize("q", [1e-6, 0.025, 0.5, 0.975, 0.999999])
def test_the_chi2_quantile_is_scipy_stats_to_the_bit(dof, q):
    from scipy.stats import chi2

    from sim_core.consistency import chi2_quantile

    assert chi2_quantile(q, dof) == float(chi2.ppf(q, dof))
