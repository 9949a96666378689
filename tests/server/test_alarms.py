"""Rig-floor alarms from a Frame and the scenario: the pipe's buckling and twist-off limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from server.alarms import alarms, pipe_load_checks
from sim_core.config import drillstring_limits, scenario_from_dict
from sim_core.twin import Twin
from sim_core.units import INCH_M

FLAGS = dict(
    run_state="running",
    safety_reason=None,
    jam_pending=False,
    behind=False,
    speed=1.0,
    achieved_speed=1.0,
    error=None,
)
# S3's targets with the thesis's 20 in build, so the twist-off limits are Table 3.3's
THESIS_BUILD = {
    "targets": [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]],
    "controller": {"kind": "pid"},
    "operation": {"survey_interval_m": None},
    "drillstring": {"build_tvd_m": 20 * INCH_M},
}


@pytest.fixture(scope="module")
def sc():
    return scenario_from_dict(THESIS_BUILD)


@pytest.fixture(scope="module")
def frame(sc):
    """A real Frame of the twin, to be given other loads and positions."""
    return Twin(sc).step()


def _with(frame, torque=0.2, wob=30.0, north=0.0, mode="DIRECTIONAL_DRILLING"):
    return dataclasses.replace(
        frame,
        td_torque_nm=torque,
        wob_n=wob,
        est_pos_i=np.array([north, 0.0, 0.3]),
        mode=mode,
        phase="directional",
    )


def _codes(out):
    return {a["code"]: a for a in out}


def test_torque_above_twist_off_is_an_alarm_naming_the_limit(sc, frame):
    out = _codes(alarms(_with(frame, torque=7.9, north=4 * INCH_M), sc, **FLAGS))
    a = out["twist_off_limit"]
    assert a["level"] == "alarm"
    assert a["message"].startswith("TD torque 7.90 N·m above twist-off limit 6.0")
    assert "at 4.0 in (0.102 m) displacement" in a["message"]
    assert "twist_off_near" not in out


def test_torque_near_twist_off_is_a_warning(sc, frame):
    limit = drillstring_limits(sc).twist_off_torque_nm(4 * INCH_M)
    near = _codes(alarms(_with(frame, torque=0.85 * limit, north=4 * INCH_M), sc, **FLAGS))
    assert near["twist_off_near"]["level"] == "warning"
    assert "at 85% of twist-off limit" in near["twist_off_near"]["message"]
    far = _codes(alarms(_with(frame, torque=0.7 * limit, north=4 * INCH_M), sc, **FLAGS))
    assert not {"twist_off_near", "twist_off_limit"} & set(far)
    # the same torque straight below the well head is far from the 21.3 N·m there
    straight = _codes(alarms(_with(frame, torque=0.85 * limit, north=0.0), sc, **FLAGS))
    assert not {"twist_off_near", "twist_off_limit"} & set(straight)


def test_wob_near_and_above_buckling(sc, frame):
    buckling = drillstring_limits(sc).max_wob_n  # 193 N for 1 m pinned-pinned
    above = _codes(alarms(_with(frame, wob=buckling + 5.0), sc, **FLAGS))
    assert above["buckling_limit"]["level"] == "alarm"
    assert f"above buckling limit {buckling:.0f} N" in above["buckling_limit"]["message"]
    near = _codes(alarms(_with(frame, wob=0.9 * buckling, mode="TAG_ROCK"), sc, **FLAGS))
    assert near["buckling_near"]["level"] == "warning"
    assert "buckling_near" not in _codes(alarms(_with(frame, wob=30.0), sc, **FLAGS))


def test_alarm_fraction_comes_from_the_scenario(frame):
    sc = scenario_from_dict({**THESIS_BUILD, "drillstring": {"alarm_fraction": 0.1}})
    out = _codes(alarms(_with(frame, wob=30.0), sc, **FLAGS))  # 30 N of 193 N: 16 %
    assert out["buckling_near"]["level"] == "warning"


def test_the_frame_that_tripped_s3_twist_off_shows_the_alarm(scenario):
    sc = scenario("s3-twist-off")
    twin = Twin(sc)
    f = twin.step()
    while "twist-off" not in f.reason:
        assert f.mode != "ABORTED" and f.t_s < sc.max_sim_time_s
        f = twin.step()
    buckling, twist = pipe_load_checks(f, sc)
    assert twist.exceeded and not buckling.exceeded
    out = _codes(alarms(f, sc, **FLAGS))
    assert out["twist_off_limit"]["message"] == twist.message()
    assert f.reason == "safety: " + twist.message()  # the display says what the supervisor saw
