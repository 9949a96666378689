"""The run's record is built from Frames alone; the Frames tell finished from stopped."""

from __future__ import annotations

from sim_core.config import scenario_from_dict
from sim_core.record import RunRecorder
from sim_core.twin import Twin
from tests.conftest import run_scenario

WALL = ("wall_time_s", "realtime_factor")


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL}


def test_a_recorder_fed_the_frames_gives_the_runs_summary():
    result = run_scenario("s3-competition-noisy")
    again = RunRecorder(result.info).extend(result.frames)
    assert _strip(again.summary()) == _strip(result.summary)
    assert len(again.transitions) == len(result.summary["transitions"]) > 5


def test_a_recorder_fed_part_of_a_run_summarises_the_run_so_far():
    result = run_scenario("s3-competition-noisy")
    half = RunRecorder(result.info).extend(result.frames[: len(result.frames) // 2])
    s = half.summary()
    assert not s["terminated"] and not s["truncated"] and s["end"] == "running"
    assert s["sim_time_s"] < result.summary["sim_time_s"]


def test_a_finished_run_is_terminated_not_truncated():
    result = run_scenario("s3-competition-noisy")
    s, last = result.summary, result.frames[-1]
    assert s["finished"] and s["terminated"] and not s["truncated"] and s["end"] == "finished"
    assert last.terminated and not last.truncated
    assert not any(f.terminated or f.truncated for f in result.frames[:-1])


def test_a_run_stopped_at_the_time_limit_is_truncated(scenario):
    data = scenario("s1-simple").model_dump()
    data["max_sim_time_s"] = 120.0
    result = Twin(scenario_from_dict(data)).run()
    s, last = result.summary, result.frames[-1]
    assert not s["finished"] and s["truncated"] and not s["terminated"]
    assert s["end"] == "time limit"
    assert last.truncated and not last.terminated
    # the first tick at or past the limit ends it (the plant's clock sums 0.1 s steps)
    assert 120.0 - 1e-6 <= s["sim_time_s"] <= 120.0 + data["dt_s"] + 1e-6
