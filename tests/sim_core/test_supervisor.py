"""The drilling state machine (SPEC §5): order of states, safety sequences, limits."""

from __future__ import annotations

import numpy as np

from sim_core.config import DrillStringConfig, OperationConfig
from sim_core.estimation import Estimate
from sim_core.sensors import Measurement
from sim_core.supervisor import Mode, Supervisor
from sim_core.units import INCH_M
from tests.conftest import run_scenario

NORMAL_ORDER = [
    "TAG_ROCK",
    "HOIST_UP",
    "INITIALIZE",
    "VERTICAL_DRILLING",
    "VERTICAL_TERMINATE",
    "ORIENT_BIT",
    "TAG_ROCK",
    "HOIST_UP",
    "INITIALIZE",
    "DIRECTIONAL_DRILLING",
    "DIRECTIONAL_TERMINATE",
    "FINISHED",
]


def _visited(summary):
    tr = summary["transitions"]
    return [tr[0]["from"]] + [t["to"] for t in tr]


def test_s1_visits_every_state_in_order():
    s = run_scenario("s1-simple").summary
    assert s["finished"]
    assert _visited(s) == NORMAL_ORDER
    times = [t["t"] for t in s["transitions"]]
    assert times == sorted(times)
    assert all(t["reason"] for t in s["transitions"])


def test_jam_runs_the_safety_sequence_and_still_finishes():
    s = run_scenario("s3-jam").summary
    assert s["finished"]
    assert s["safety_sequences"] == 1
    seq = _visited(s)
    i = seq.index("DIRECTIONAL_DRILLING")
    # drilling → safety hoist → orient → tag → hoist → initialize → drilling again
    assert seq[i : i + 7] == [
        "DIRECTIONAL_DRILLING",
        "HOIST_UP",
        "ORIENT_BIT",
        "TAG_ROCK",
        "HOIST_UP",
        "INITIALIZE",
        "DIRECTIONAL_DRILLING",
    ]
    safety = [t for t in s["transitions"] if t["reason"].startswith("safety")]
    assert len(safety) == 1 and "ROP" in safety[0]["reason"]


def _m(wob=30.0, torque=0.2, pos=0.05):
    return Measurement(0.0, pos, 0.0, 0.0, 0.0, torque, wob, 0.0, 0.0, 0.0)


def _e(depth=0.05, rop=1e-3, on_bottom=True, north=0.0):
    x = np.zeros(6)
    x[0] = depth  # {Ic}: x_c = TVD, z_c = −north
    x[2] = -north
    return Estimate(x, 30.0, np.zeros(2), np.zeros(6), depth, depth, rop, on_bottom)


def _drilling_supervisor(drillstring=None, **op):
    op.setdefault("survey_interval_m", None)  # these tests are about the safety checks
    sup = Supervisor(OperationConfig(**op), 0.8, 1.1e-3, 60.0, 2.0, drillstring=drillstring)
    sup.mode = Mode.VERTICAL_DRILLING
    sup.queue = []
    return sup


def test_wob_above_limit_starts_safety_sequence_at_once():
    sup = _drilling_supervisor(wob_limit_n=80.0)
    assert sup.step(1.0, _m(wob=50.0), _e()) == Mode.VERTICAL_DRILLING
    assert sup.step(1.1, _m(wob=81.0), _e()) == Mode.HOIST_UP
    assert sup.transitions[-1].reason.startswith("safety: WOB")
    assert sup.queue == [Mode.TAG_ROCK, Mode.HOIST_UP, Mode.INITIALIZE, Mode.VERTICAL_DRILLING]


def test_torque_limit_and_low_rop_need_time_on_bottom():
    sup = _drilling_supervisor(torque_limit_nm=5.0, rop_low_time_s=3.0)
    t = 0.0
    for _ in range(50):  # 5 s on bottom with no ROP: grace 3 s, then 3 s low → not yet
        t += 0.1
        mode = sup.step(t, _m(), _e(rop=0.0))
    assert mode == Mode.VERTICAL_DRILLING
    for _ in range(20):
        t += 0.1
        mode = sup.step(t, _m(), _e(rop=0.0))
    assert mode == Mode.HOIST_UP and "ROP" in sup.reason
    sup2 = _drilling_supervisor(torque_limit_nm=5.0)
    assert sup2.step(0.1, _m(torque=6.0), _e()) == Mode.HOIST_UP


def test_gives_up_after_too_many_safety_sequences():
    sup = _drilling_supervisor(max_safety_sequences=2)
    for k in range(3):
        sup.mode = Mode.VERTICAL_DRILLING
        sup.safety(float(k), "test")
    assert sup.mode == Mode.ABORTED


# ----------------------------------------------------------------------------- pipe limits
THESIS_PIPE = DrillStringConfig().limits()  # 6061-T6, 20 in build: Table 3.3


def test_torque_above_twist_off_starts_safety_sequence_naming_the_limit():
    # operator's torque limit out of the way: the pipe's limit decides
    sup = _drilling_supervisor(THESIS_PIPE, torque_limit_nm=19.0)
    h = 4 * INCH_M  # Table 3.3: 6.0 N·m
    assert sup.step(1.0, _m(torque=5.5), _e(north=h)) == Mode.VERTICAL_DRILLING
    # the same torque with the bit straight below the well head: limit 21.3 N·m, no trip
    assert sup.step(1.1, _m(torque=7.9), _e(north=0.0)) == Mode.VERTICAL_DRILLING
    assert sup.step(1.2, _m(torque=7.9), _e(north=h)) == Mode.HOIST_UP
    reason = sup.transitions[-1].reason
    assert reason.startswith("safety: TD torque 7.90 N·m above twist-off limit 6.0")
    assert "at 4.0 in (0.102 m) displacement" in reason
    assert sup.queue == [Mode.TAG_ROCK, Mode.HOIST_UP, Mode.INITIALIZE, Mode.VERTICAL_DRILLING]


def test_wob_above_buckling_starts_safety_sequence_naming_the_limit():
    pipe = DrillStringConfig(free_length_m=2.0).limits()  # Euler load ≈ 48 N
    sup = _drilling_supervisor(pipe, wob_limit_n=80.0)
    assert sup.step(1.0, _m(wob=40.0), _e()) == Mode.VERTICAL_DRILLING
    assert sup.step(1.1, _m(wob=50.0), _e()) == Mode.HOIST_UP
    assert sup.transitions[-1].reason == (
        f"safety: WOB 50 N above buckling limit {pipe.max_wob_n:.0f} N (2.00 m unsupported, K 1)"
    )


def test_operation_limits_still_trip_with_the_pipe_limits_on():
    sup = _drilling_supervisor(THESIS_PIPE, torque_limit_nm=5.0)
    assert sup.step(0.1, _m(torque=5.5), _e()) == Mode.HOIST_UP  # below twist-off 21.3 N·m
    assert "limit 5.0 N·m" in sup.reason
    sup = _drilling_supervisor(THESIS_PIPE, wob_limit_n=80.0)
    assert sup.step(0.1, _m(wob=81.0), _e()) == Mode.HOIST_UP  # below buckling 193 N
    assert "limit 80 N" in sup.reason


def test_steel_pipe_trips_on_twist_off_and_the_run_ends_with_the_reason():
    s = run_scenario("s3-twist-off").summary
    assert s["final_mode"] == "ABORTED" and not s["finished"]
    safety = [t for t in s["transitions"] if "twist-off limit" in t["reason"]]
    assert safety and safety[0]["reason"].startswith("safety: TD torque")
    assert safety[0]["from"] == "DIRECTIONAL_DRILLING"
    last = s["transitions"][-1]
    assert last["to"] == "ABORTED"
    assert last["reason"].startswith("gave up after 2 safety sequences: TD torque")
    assert "twist-off limit" in last["reason"]
    # the planner said so first: the path and the BHA bend the steel pipe below 4.86 m
    assert sum("below the drill pipe's minimum 4.86 m" in w for w in s["path_warnings"]) == 2


def test_aluminium_pipe_does_not_trip_on_the_same_well():
    # s3-twist-off with the default 6061-T6 pipe is s3-competition-noisy
    s = run_scenario("s3-competition-noisy").summary
    assert s["finished"]
    assert not any(
        "buckling" in t["reason"] or "twist-off" in t["reason"] for t in s["transitions"]
    )
