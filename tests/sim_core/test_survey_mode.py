"""Survey mode (SPEC §5, §13): the supervisor's survey stages, the stations, their accuracy, the
projection to the bit, guidance in the Frame, and the accuracy bar with surveys on."""

from __future__ import annotations

import math
import statistics
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, OperationConfig, load_scenario
from sim_core.estimation import Estimate
from sim_core.frames import tangent_from_inclination_azimuth
from sim_core.sensors import Measurement, gravity_tilt_angles
from sim_core.supervisor import Mode, Supervisor
from sim_core.survey import SurveyStation
from sim_core.survey_mode import SurveyLog, SurveyRecord, correct_tilt_for_bias
from sim_core.twin import Twin
from tests.conftest import SCENARIOS

THESIS_PID_SPLINE_M = 0.0587


def with_surveys(name: str, **op):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    upd = {"survey_interval_m": DEFAULT_SURVEY_INTERVAL_M, **op}
    return sc.model_copy(update={"operation": sc.operation.model_copy(update=upd)})


@cache
def s3_clean_run():
    """S3 noise-free with surveys every 2.5 cm: the RunResult and every 50th Frame."""
    result = Twin(with_surveys("s3-competition")).run()
    return result, result.frames[49::50]


def truth_at_md(twin_frames, md):
    rows = [f.truth for f in twin_frames]
    mds = np.array([r.l_drilled_m for r in rows])
    pos = np.array([r.pos_i for r in rows])
    u, idx = np.unique(mds, return_index=True)
    return np.array([np.interp(md, u, pos[idx, k]) for k in range(3)])


# ----------------------------------------------------------------------------- supervisor
def _m(t, wob=30.0, pos=0.2):
    return Measurement(t, pos, 0.0, 0.0, 0.0, 0.2, wob, 0.0, 0.0, 0.0)


def _e(md, wob=30.0, on_bottom=True, depth=0.3):
    x = np.zeros(6)
    x[0] = depth
    bit_md = md - wob / 1000.0
    return Estimate(x, wob, np.zeros(2), np.zeros(6), md, bit_md, 1e-3, on_bottom)


def test_supervisor_runs_the_survey_stages_and_resumes_drilling():
    op = OperationConfig(survey_interval_m=0.025, survey_settle_s=1.0, survey_average_s=2.0)
    sup = Supervisor(op, 0.8, 1e-3, 60.0, 2.0, survey_offset_m=0.1)
    sup.mode, sup.phase, sup.queue = Mode.DIRECTIONAL_DRILLING, "directional", []
    sup.next_survey_md = 0.2
    assert sup.step(0.0, _m(0.0), _e(0.29)) == Mode.DIRECTIONAL_DRILLING  # surveyed MD 0.19
    assert sup.step(0.1, _m(0.1), _e(0.301)) == Mode.SURVEY  # surveyed MD 0.201
    assert sup.queue == [Mode.DIRECTIONAL_DRILLING]
    assert sup.next_survey_md == pytest.approx(0.225)
    # entering latches the pickup: the bit (hoist less the spring's 3 cm) 5 mm off bottom
    sup.step(0.2, _m(0.2, pos=0.33), _e(0.30))
    assert sup.survey_stage == "pickup"
    assert sup.hoist_target_m == pytest.approx(0.30 - 0.03 - 0.005)
    sup.step(0.3, _m(0.3, wob=0.0, pos=0.26), _e(0.30, wob=0.0, on_bottom=False))
    assert sup.survey_stage == "settle"
    t, stages, ready = 0.3, [], []
    while sup.mode == Mode.SURVEY:
        t += 0.1
        sup.step(t, _m(t, wob=0.0, pos=0.26), _e(0.30, wob=0.0, on_bottom=False))
        stages.append(sup.survey_stage)
        ready.append(sup.survey_ready)
    assert sup.mode == Mode.DIRECTIONAL_DRILLING
    assert stages.count("measure") == pytest.approx(20, abs=1)  # 2 s at 0.1 s
    assert sum(ready) == 1 and sup.survey_count == 1
    assert sup.transitions[-1].reason == "survey 1 taken"


def test_surveys_at_kickoff_and_total_depth_and_off_when_null():
    op = OperationConfig(survey_interval_m=0.025)
    sup = Supervisor(op, 0.8, 1e-3, 60.0, 2.0, survey_offset_m=0.1)
    sup.mode, sup.queue = Mode.VERTICAL_DRILLING, []
    sup.next_survey_md = 1.0
    e = _e(0.1016)
    e.x[0] = 0.1017
    assert sup.step(0.0, _m(0.0), e) == Mode.SURVEY
    assert sup.queue[0] == Mode.VERTICAL_TERMINATE and "kick-off" in sup.reason
    sup.mode, sup.phase, sup.queue = Mode.DIRECTIONAL_DRILLING, "directional", []
    e.x[0] = 0.8001
    assert sup.step(1.0, _m(1.0), e) == Mode.SURVEY
    assert sup.queue == [Mode.DIRECTIONAL_TERMINATE, Mode.FINISHED]
    off = Supervisor(OperationConfig(survey_interval_m=None), 0.8, 1e-3, 60.0, 2.0)
    off.mode, off.phase = Mode.DIRECTIONAL_DRILLING, "directional"
    assert off.step(0.0, _m(0.0), _e(0.5)) == Mode.DIRECTIONAL_DRILLING
    assert OperationConfig().survey_interval_m == DEFAULT_SURVEY_INTERVAL_M == 0.025


# ----------------------------------------------------------------------------- pieces
@settings(max_examples=100, deadline=None)
@given(
    phi=st.floats(-3.0, 3.0),
    theta=st.floats(-0.6, 0.6),
    psi=st.floats(-0.6, 0.6),
    by=st.floats(-0.08, 0.08),
    bz=st.floats(-0.08, 0.08),
)
def test_bias_correction_inverts_the_imu_model(phi, theta, psi, by, bz):
    th_m, ps_m = gravity_tilt_angles(phi, theta, psi, (0.0, by, bz))
    th, ps = correct_tilt_for_bias(phi, th_m, ps_m, (by, bz))
    assert th == pytest.approx(theta, abs=1e-9)
    assert ps == pytest.approx(psi, abs=1e-9)


def _record(station: SurveyStation) -> SurveyRecord:
    return SurveyRecord(
        station, station.md_m, station.md_m, 0.0, 20, 0.0, 0.0, 0.0, "gravity", (0.0, 0.0)
    )


def test_projection_to_bit_continues_the_last_arc_or_meets_the_bit_direction():
    # stations on a 1 m radius build arc (azimuth 30°): projection continues it exactly
    r, az = 1.0, math.radians(30)
    log = SurveyLog(tie_in=SurveyStation(0.0, 0.0, az))
    for md in (0.1, 0.2, 0.3):
        rec = log.add(_record(SurveyStation(md, md / r, az)))
        assert rec.position_i is not None
    p, st_bit = log.projected_to_bit(0.45)
    h = r * (1 - math.cos(0.45 / r))
    np.testing.assert_allclose(
        p, [h * math.cos(az), h * math.sin(az), r * math.sin(0.45 / r)], atol=1e-12
    )
    assert st_bit.inclination_rad == pytest.approx(0.45)
    # with the bit direction given: the minimum-curvature arc to it
    t_bit = tangent_from_inclination_azimuth(0.45, az)
    p2, _ = log.projected_to_bit(0.45, t_bit)
    np.testing.assert_allclose(p2, p, atol=1e-12)


def test_ekf_position_update_moves_towards_the_measurement():
    from sim_core.config import EstimatorConfig
    from sim_core.estimation import EKFEstimator
    from sim_core.model import ModelParams

    sc = load_scenario(SCENARIOS / "s3-competition.yaml")
    ekf = EKFEstimator(EstimatorConfig(), ModelParams.from_scenario(sc), 0.1, 10.0)
    p_before = ekf.ekf.P[0, 0]
    est = ekf.position_update(np.array([0.01, 0.0, 0.1]), std_m=0.003)
    # from x = 0 with P0 = 0.003 m² and R = 9e-6 m² (uncorrelated): x̂ = P0/(P0 + R)·z
    gain = 0.003 / (0.003 + 0.003**2)
    pos_i = np.array([-est.x[2], est.x[1], est.x[0]])
    np.testing.assert_allclose(pos_i, gain * np.array([0.01, 0.0, 0.1]), atol=1e-12)
    assert ekf.ekf.P[0, 0] < 0.01 * p_before


# ----------------------------------------------------------------------------- closed loop
def test_s3_stations_appear_at_the_interval_and_follow_the_truth():
    result, frames = s3_clean_run()
    assert result.summary["final_mode"] == Mode.FINISHED
    log = result.survey
    assert all(r.qualified for r in log.records)
    md = np.array([s.md_m for s in log.stations()[1:]])
    gaps = np.diff(md)
    # pilot at the bit every 2.5 cm, a kick-off survey, then every 2.5 cm of surveyed MD
    # (each station 5 mm up-hole of the interval mark: the bit is picked up off bottom)
    interval = DEFAULT_SURVEY_INTERVAL_M
    regular = gaps[np.abs(gaps - interval) < 1e-3]
    assert len(regular) >= len(gaps) - 3
    assert md[-1] > 0.7 and len(md) >= 28
    # every station against the true hole at its MD (noise-free run)
    pos = log.positions_i()[1:]
    err = [np.linalg.norm(p - truth_at_md(frames, m)) for p, m in zip(pos, md, strict=True)]
    print(
        f"S3 clean: {len(md)} stations, position error median {np.median(err):.4f} m, max {max(err):.4f} m"
    )
    assert max(err) < 0.010
    s = result.summary
    assert s["state_durations"]["SURVEY"] > 0
    assert s["survey"]["stations"] == len(md)


def test_frames_carry_truth_and_survey_guidance():
    result, frames = s3_clean_run()
    late = [f for f in frames if f.survey_count > 5]
    assert late
    f = late[len(late) // 2]
    n = len(result.info.targets_i)
    assert len(f.guidance) == len(f.guidance_truth) == len(f.guidance_survey) == n
    # the rig's, the truth's and the survey's guidance agree on the far target to ~1 cm
    far = [g[-1].distance_3d_m for g in (f.guidance, f.guidance_truth, f.guidance_survey)]
    assert max(far) - min(far) < 0.015
    assert {fr.survey_stage for fr in frames} >= {None}
    assert [e["target"] for e in result.summary["guidance_at_targets"]] == list(range(n))


@pytest.mark.slow
def test_s3_noisy_with_surveys_meets_the_accuracy_bar():
    sc = with_surveys("s3-competition-noisy")
    scores, stations = [], []
    for seed in range(10):
        s = Twin(sc, seed=seed).run().summary
        assert s["finished"], f"seed {seed}: {s['final_mode']}"
        scores.append(s["score_actual"])
        stations.append(s["survey"]["stations"])
    med = statistics.median(scores)
    print(f"S3 noisy + surveys: median {med:.4f} m, min {min(scores):.4f}, max {max(scores):.4f}")
    assert min(stations) >= 28
    assert med <= THESIS_PID_SPLINE_M
