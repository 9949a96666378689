"""The twin loop: determinism (same scenario + seed → the same Frames) and basic bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_core.twin import Twin, up_the_hole_i
from tests.conftest import run_scenario


def _strip(summary):
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "realtime_factor")}


def test_same_scenario_and_seed_give_identical_runs(scenario):
    sc = scenario("s3-competition-noisy")
    a = Twin(sc).run()
    b = run_scenario("s3-competition-noisy")
    assert _strip(a.summary) == _strip(b.summary)
    assert len(a.rows) == len(b.rows)
    for ra, rb in zip(a.rows[::97], b.rows[::97], strict=True):
        assert ra == rb or all(
            (x == y) or (isinstance(x, float) and np.isnan(x) and np.isnan(y))
            for x, y in zip(ra.values(), rb.values(), strict=True)
        )


def test_another_seed_gives_another_noisy_run(scenario):
    a = run_scenario("s3-competition-noisy")
    b = Twin(scenario("s3-competition-noisy"), seed=123).run()
    assert a.summary["score_actual"] != b.summary["score_actual"]


def test_summary_has_the_documented_fields():
    s = run_scenario("s1-simple").summary
    for k in (
        "score_actual",
        "score_estimated",
        "target_errors_actual",
        "target_errors_estimated",
        "finished",
        "sim_time_s",
        "wall_time_s",
        "state_durations",
        "transitions",
        "controller",
        "path_method",
        "bent_angle_deg",
        "seed",
    ):
        assert k in s, k
    assert len(s["target_errors_actual"]) == 3
    assert abs(sum(s["state_durations"].values()) - s["sim_time_s"]) < 1e-6
    assert s["score_actual"] == sum(s["target_errors_actual"])


def test_s1_noise_free_pid_is_within_a_centimetre():
    s = run_scenario("s1-simple").summary
    assert s["score_actual"] <= 0.010


def test_frames_carry_truth_and_estimate(scenario):
    f = Twin(scenario("s1-simple")).step()
    assert f.truth is not None and f.mode == "TAG_ROCK" and f.est_pos_i.shape == (3,)


def test_every_project_scenario_loads(scenario):
    from tests.conftest import SCENARIOS

    names = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    assert "s3-jam" in names
    for n in names:
        sc = scenario(n)
        assert sc.name == n, f"{n}.yaml has name {sc.name}"


def test_physical_imu_run_finishes(scenario):
    s = Twin(scenario("s3-physical-imu")).run().summary
    assert s["finished"]
    assert s["score_actual"] < 0.1


def _digest(f) -> tuple:
    return (
        f.t_s,
        f.mode,
        f.wob_n,
        f.imu_phi,
        f.imu_theta,
        *f.est_pos_i,
        f.cmd_td_rpm,
        f.cmd_hm_rpm,
    )


def test_every_scenario_is_reproducible_from_its_seed(scenario):
    """Same scenario + same seed → the same Frames (through the pilot hole, past the kick-off)."""
    from tests.conftest import SCENARIOS

    for path in sorted(SCENARIOS.glob("*.yaml")):
        sc = scenario(path.stem)
        tw = Twin(sc)
        a, after = [], None
        while after is None or len(a) < after + 100:
            a.append(_digest(tw.step()))
            if after is None and a[-1][1] == "DIRECTIONAL_DRILLING":
                after = len(a)
            assert len(a) < 5000, f"{path.name} never kicked off"
        tw2 = Twin(sc)
        b = [_digest(tw2.step()) for _ in range(len(a))]
        assert a == b, f"{path.name} is not reproducible"


def test_the_bit_off_bottom_is_up_the_hole_from_the_hole_bottom():
    frames = run_scenario("s3-competition-noisy").frames
    off = [f for f in frames if f.est_md_m - f.est_bit_md_m > 0.01 and f.est_md_m > 0.2]
    on = [f for f in frames if f.on_bottom and f.mode == "DIRECTIONAL_DRILLING"]
    assert off and on
    for f in off[::50]:
        back = np.linalg.norm(f.est_pos_i - f.est_bit_pos_i)
        assert back == pytest.approx(f.est_md_m - f.est_bit_md_m, rel=1e-9)
        assert f.est_bit_pos_i[2] < f.est_pos_i[2]  # above the hole bottom
    for f in on[::50]:
        assert np.linalg.norm(f.est_pos_i - f.est_bit_pos_i) < 1e-3


WALL_CLOCK = ("wall_time_s", "realtime_factor")


def _headless_pair(sc, seed):
    full = Twin(sc, seed=seed).run()
    fast = Twin(sc, seed=seed).run(headless=True)
    return full, fast


def _same_summary(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if k not in WALL_CLOCK:
            assert a[k] == b[k], k


def test_headless_run_has_the_same_summary_with_surveys_and_a_jam():
    from sim_core.config import scenario_from_dict

    sc = scenario_from_dict(
        {
            "targets": [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]],
            "noise": {"acc_bias": 0.05, "acc_noise": 0.01, "w_omega": 1e-8, "w_pos": 1e-8},
            "operation": {"survey_interval_m": 0.025},
            "events": [{"action": "jam", "at_depth_m": 0.35}],
        }
    )
    full, fast = _headless_pair(sc, seed=3)
    s = full.summary
    assert s["finished"] and s["survey"]["stations"] > 10 and s["safety_sequences"] >= 1
    assert len(s["guidance_at_targets"]) == 3
    _same_summary(s, fast.summary)
    assert len(fast.frames) < len(full.frames) // 10  # only the ticks with events


def test_headless_nmpc_run_with_fallbacks_has_the_same_summary():
    from sim_core.config import scenario_from_dict

    sc = scenario_from_dict(
        {
            "targets": [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]],
            "controller": {"kind": "nmpc"},
            "operation": {"survey_interval_m": None},
            "events": [{"action": "solver_failure", "at_depth_m": 0.3, "duration_s": 10.0}],
        }
    )
    full, fast = _headless_pair(sc, seed=1)
    assert full.summary["fallbacks"] >= 9
    _same_summary(full.summary, fast.summary)


def test_a_checkpoint_can_abandon_the_build_and_changes_nothing_otherwise(scenario):
    sc = scenario("s3-competition-noisy")
    calls: list[int] = []

    class Stop(Exception):
        pass

    def stop_first() -> None:
        calls.append(1)
        raise Stop

    with pytest.raises(Stop):
        Twin(sc, checkpoint=stop_first)
    assert calls == [1]  # abandoned at the first checkpoint, after the reference path
    checked = Twin(sc, checkpoint=lambda: calls.append(2))
    assert calls.count(2) >= 3
    plain = Twin(sc)
    for _ in range(20):
        a, b = checked.step(), plain.step()
    np.testing.assert_array_equal(a.est_pos_i, b.est_pos_i)
    assert a.t_s == b.t_s and a.mode == b.mode


_F = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0]))
_V3 = st.lists(_F, min_size=3, max_size=3).map(np.array)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@given(_V3, _V3, st.one_of(st.floats(0.0, 10.0), st.just(0.0)))
def test_up_the_hole_is_the_array_expression_bit_for_bit(bit, tangent, off):
    assert up_the_hole_i(bit, tangent, off).tobytes() == (bit - off * tangent).tobytes()
