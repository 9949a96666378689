"""Shadow mode (sim_core/shadow.py): the model beside the rig, re-anchored, alarmed."""

from __future__ import annotations

import math

from sim_core.config import load_scenario
from sim_core.twin import Twin
from tests.conftest import SCENARIOS


def _frames(name: str, seed: int, n: int):
    twin = Twin(load_scenario(SCENARIOS / f"{name}.yaml"), seed=seed)
    return twin, [twin.step() for _ in range(n)]


def test_simulated_rig_follows_the_model_and_is_re_anchored():
    twin, frames = _frames("s3-competition-noisy", 2, 1500)
    cfg = twin.sc.shadow
    sh = [f.shadow for f in frames]
    assert all(s.inputs == "commands" for s in sh)  # the simulated rig acts on the twin's
    # the same plant without process noise: WOB and the string position are predicted exactly
    assert max(abs(s.res_wob_n) for s in sh) < 1e-6
    assert max(abs(s.res_depth_m) for s in sh) < 1e-9
    # the IMU's noise (0.01 g) and the bias the EKF has not learnt yet: within the threshold
    assert max(abs(math.degrees(s.mean_inc_rad)) for s in sh[10:]) < cfg.inc_threshold_deg
    assert not any(s.alarms for s in sh)
    # re-anchored every horizon: the prediction never runs longer than that
    assert max(s.since_anchor_s for s in sh) < cfg.horizon_s
    assert twin.shadow.anchors == math.ceil(frames[-1].t_s / cfg.horizon_s + 1e-9)


def test_a_jam_shows_as_a_wob_residual():
    """The model does not know the motor stalled: it expects the bit to drill off the weight
    the rig still holds. (The supervisor hoists within ~4 s, before the residual reaches the
    15 N threshold: measured 4.8 N.)"""
    twin, frames = _frames("s3-jam", 1, 4000)
    jammed = [f for f in frames if f.truth.jammed]
    assert jammed, "the scenario's jam did not come"
    t_jam = jammed[0].t_s
    before = [f.shadow for f in frames if f.t_s < t_jam]
    assert max(abs(s.res_wob_n) for s in before) < 1e-6
    assert max(s.mean_wob_n for s in (f.shadow for f in jammed)) > 3.0


def test_off_and_headless_frames_carry_no_shadow():
    sc = load_scenario(SCENARIOS / "s3-competition-noisy.yaml")
    off = sc.model_copy(update={"shadow": sc.shadow.model_copy(update={"enabled": False})})
    assert Twin(off).step().shadow is None
    twin = Twin(sc)
    frame, _ = twin._tick(headless=True)
    assert frame is None or frame.shadow is None
