"""The floor solve reproduces SPEC §12's physical floors (curvature-only, kick-off at 4 in)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim_core.config import load_scenario
from sim_core.model import ModelParams
from sim_core.planning.floor import floor_solve

SCEN = Path(__file__).resolve().parents[3] / "scenarios"


@pytest.mark.parametrize(
    ("name", "alpha", "expect_m", "tol_m"),
    [
        ("s1-simple", 5.1, 0.006, 0.0015),
        ("s2-azimuth", 5.1, 0.008, 0.0015),
        ("s3-competition", 5.1, 0.025, 0.0015),
        ("s3-competition", 6.0, 0.004, 0.001),
        ("s3-competition", 8.0, 0.0, 0.0005),
    ],
)
def test_floor_matches_the_spec(name, alpha, expect_m, tol_m):
    res = floor_solve(load_scenario(SCEN / f"{name}.yaml"), alpha)
    assert res.status == "Solve_Succeeded"
    assert abs(res.cost_m - expect_m) <= tol_m, res.cost_m
    assert len(res.misses_m) == 3
    assert res.cost_m == pytest.approx(sum(res.misses_m))


def test_floor_path_leaves_the_pilot_vertically_and_respects_the_curvature():
    sc = load_scenario(SCEN / "s3-competition.yaml")
    res = floor_solve(sc, 5.1)
    p = res.path_i
    np.testing.assert_allclose(p[0], [0.0, 0.0, sc.operation.pilot_depth_m], atol=1e-9)
    d = np.diff(p, axis=0)
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_allclose(t[0], [0.0, 0.0, 1.0], atol=0.02)
    # turning angle between segments per metre ≤ the BHA's DLS (2α/(L1+L2)), 5 % for sampling
    ang = np.arccos(np.clip(np.einsum("ij,ij->i", t[:-1], t[1:]), -1.0, 1.0))
    ds = 0.5 * (np.linalg.norm(d[:-1], axis=1) + np.linalg.norm(d[1:], axis=1))
    assert float(np.max(ang / ds)) <= 1.05 * ModelParams.from_scenario(sc).dls_rad_m


def test_a_larger_bent_angle_never_has_a_higher_floor():
    sc = load_scenario(SCEN / "s3-competition.yaml")
    costs = [floor_solve(sc, a).cost_m for a in (4.0, 5.1, 6.0)]
    assert costs[0] > costs[1] > costs[2]
