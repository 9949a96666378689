"""NMPC path planner: registered, hits reachable targets, cost ranks bent angles, fast enough."""

from __future__ import annotations

import numpy as np

from sim_core.config import scenario_from_dict
from sim_core.model import ModelParams
from sim_core.planning import PATH_BUILDERS, build_path
from sim_core.planning.nmpc_path import plan

S1 = [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]]
S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.20, 0.05, 0.8]]
KICK = np.array([0.0, 0.0, 0.1016])


def test_registered():
    assert "nmpc" in PATH_BUILDERS


def test_plan_reaches_s1_and_respects_the_bha():
    sc = scenario_from_dict({"targets": S1, "path": {"method": "nmpc"}})
    p = ModelParams.from_scenario(sc)
    path = build_path("nmpc", KICK, np.array(S1), scenario=sc, params=p)
    assert path.method == "nmpc"
    assert np.allclose(path.points_i[0], KICK)
    assert path.info["cost_m"] < 0.02
    # the path ends at the last target's depth and passes near each target
    assert abs(path.points_i[-1, 2] - 0.8) < 1e-9
    for t in S1:
        d = np.min(np.linalg.norm(path.points_i - np.array(t), axis=1))
        assert d < 0.01


def test_cost_ranks_bent_angles():
    sc = scenario_from_dict({"targets": S3})
    costs = {}
    for a in (3.0, 5.1, 8.0):
        r = plan(KICK, np.array(S3), ModelParams.from_scenario(sc, a), slide_max=0.85)
        costs[a] = r.cost_m
        assert abs(r.cost_m - sum(r.misses_m)) < 1e-12
        assert np.all(r.slide_fraction <= 0.85 + 1e-6)
    assert costs[3.0] > costs[5.1] >= costs[8.0] - 1e-4


def test_a_configuration_is_planned_once_and_each_caller_gets_its_own_copy():
    import importlib

    nmpc_path = importlib.import_module("sim_core.planning.nmpc_path")  # (the module)
    sc = scenario_from_dict({"targets": S3})
    p = ModelParams.from_scenario(sc, 4.0)
    before = nmpc_path._cached_plan.cache_info()
    a = plan(KICK, np.array(S3), p, slide_max=0.8)
    b = plan(KICK.copy(), np.array(S3), p, slide_max=0.8)
    info = nmpc_path._cached_plan.cache_info()
    assert info.misses == before.misses + 1 and info.hits == before.hits + 1
    assert a.cost_m == b.cost_m and a.path is not b.path
    np.testing.assert_array_equal(a.path.points_i, b.path.points_i)
    a.tool_face_rad[:] = 0.0  # a caller's change does not reach the next caller
    c = plan(KICK, np.array(S3), p, slide_max=0.8)
    np.testing.assert_array_equal(c.tool_face_rad, b.tool_face_rad)
    # another bent angle is another configuration: solved, not the cached plan
    d = plan(KICK, np.array(S3), ModelParams.from_scenario(sc, 6.0), slide_max=0.8)
    assert nmpc_path._cached_plan.cache_info().misses == info.misses + 1
    assert d.cost_m != a.cost_m
