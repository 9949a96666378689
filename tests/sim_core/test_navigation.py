"""Navigation: the hole direction at the bit from the attitude, the estimate's covariance."""

from __future__ import annotations

import copy
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from sim_core.config import load_scenario
from sim_core.frames import bit_direction_i
from sim_core.model import ModelParams, ParamStore
from sim_core.navigation import Fix, HoleDirection, Navigation, unit_of


def test_hole_direction_from_a_fixed_attitude_is_the_bit_direction():

    hd = HoleDirection()
    for _ in range(200):
        u = hd.update_attitude(0.4, 0.2, -0.1, 0.09, 1e-4)
    np.testing.assert_allclose(u, bit_direction_i(0.4, 0.2, -0.1, 0.09), atol=1e-3)
    assert hd.update_attitude(3.0, 0.0, 0.0, 0.09, 0.0) is not None  # no MD: unchanged
    np.testing.assert_allclose(hd.unit, u, atol=1e-15)


def test_feeding_without_the_unit_gives_the_same_unit_bit_for_bit():
    """`feed_attitude` (the truth's hole: its unit worked out only when read) is
    `update_attitude`'s memory and unit, to the bit."""
    eager, lazy = HoleDirection(), HoleDirection()
    rng = np.random.default_rng(5)
    for phi, theta, psi in rng.uniform(-1.0, 1.0, (300, 3)):
        inc = float(rng.choice([0.0, rng.uniform(0.0, 2e-4)]))
        u = eager.update_attitude(phi, theta, psi, 0.09, inc)
        lazy.feed_attitude(phi, theta, psi, 0.09, inc)
        assert lazy.memory_i == eager.memory_i
        assert np.array_equal(lazy.unit, u)


def test_fix_works_out_the_true_direction_from_the_memory_on_first_read():
    memory = (0.001, -0.002, 0.0025)
    bit = np.array([0.1, 0.2, 0.3])
    fix = Fix(bit, unit_of(memory), bit + 1e-3, memory)
    t = fix.true_tangent_i
    assert np.array_equal(t, np.array(memory) / np.linalg.norm(memory))
    assert fix.true_tangent_i is t  # worked out once
    assert Fix(bit, t).true_tangent_i is None and Fix(bit, t).true_bit_i is None
    with pytest.raises(AttributeError):
        fix.bit_i = bit  # read-only, as the frozen record it replaced
    for twin in (copy.deepcopy(fix), pickle.loads(pickle.dumps(fix))):
        assert np.array_equal(twin.true_tangent_i, t) and np.array_equal(twin.bit_i, bit)
    assert "true_tangent_i=array" in repr(fix)


def test_fix_works_out_the_estimated_direction_from_the_memory_on_first_read():
    memory = (0.002, 0.001, 0.0029)
    fix = Fix(np.zeros(3), memory)
    t = fix.tangent_i
    assert np.array_equal(t, unit_of(memory)) and fix.tangent_i is t
    given = np.array([0.0, 0.0, 1.0])
    assert Fix(np.zeros(3), given).tangent_i is given  # a unit vector given is kept as it is


def test_navigation_hands_out_the_hole_directions_the_eager_memory_gives():
    """The estimated and the true hole directions of each tick's Fix (worked out when read)
    are the unit vectors of `HoleDirection.update_attitude`, bit for bit."""
    store = ParamStore(
        ModelParams.from_scenario(load_scenario("scenarios/s3-competition-noisy.yaml"))
    )
    alpha = store.params.alpha_rad
    nav = Navigation(store)
    eager, eager_true = HoleDirection(), HoleDirection()
    rng = np.random.default_rng(2)
    md = md_true = 0.0
    att = att_true = (0.0, 0.0, 0.0)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-0.01, 0.01, 3), rng.uniform(-0.3, 0.3, 3)])
        md_new, md_true_new = md + rng.uniform(0.0, 1e-4), md_true + rng.uniform(0.0, 1e-4)
        est = SimpleNamespace(x=x, md_m=md_new)
        truth = SimpleNamespace(x=x + 1e-3, l_drilled_m=md_true_new)
        fix = nav.update(est, truth)
        want = eager.update_attitude(*att, alpha, md_new - md)
        want_true = eager_true.update_attitude(*att_true, alpha, md_true_new - md_true)
        assert np.array_equal(fix.tangent_i, want)
        assert np.array_equal(fix.true_tangent_i, want_true)
        md, md_true = md_new, md_true_new
        att, att_true = tuple(x[3:6].tolist()), tuple((x + 1e-3)[3:6].tolist())
