"""The definitive survey of a run (SPEC §13) as CSV text: from survey stations, from the
estimator's history (surveys off) and from a live twin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, load_scenario
from sim_core.deliverables import survey_csv_text
from sim_core.record import RunRecorder
from sim_core.survey import parse_survey_csv
from sim_core.twin import Twin
from tests.conftest import SCENARIOS, surveyed_run

HEADER_KEYS = (
    "well_centre_reference",
    "magnetic_declination_deg",
    "dip_deg",
    "total_field_nT",
    "error_model",
    "units",
    "method",
    "projection_to_bit",
    "source",
)


def _scenario(name: str, interval):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    op = sc.operation.model_copy(update={"survey_interval_m": interval})
    return sc.model_copy(update={"operation": op})


def test_survey_csv_from_a_surveyed_run():
    r = surveyed_run()
    header, rows = parse_survey_csv(survey_csv_text(r))
    for k in HEADER_KEYS:
        assert k in header
    assert header["dip_deg"] == str(r.scenario.noise.magnetic_dip_deg)
    assert "SURVEY mode" in header["source"]
    assert list(rows[0])[:7] == [
        "md_m",
        "inclination_deg",
        "azimuth_deg",
        "tvd_m",
        "north_m",
        "east_m",
        "dls_deg_m",
    ]
    # tie-in, every definitive station, and the bit
    assert len(rows) == len(r.survey) + 2
    assert rows[0]["md_m"] == 0.0 and rows[0]["inclination_deg"] == 0.0
    assert [x["kind"] for x in rows[-2:]] == ["survey", "projected"]
    md = [x["md_m"] for x in rows]
    assert md == sorted(md)
    assert rows[-1]["md_m"] == pytest.approx(r.frames[-1].est_md_m, abs=1e-6)
    # positions are the survey log's minimum curvature
    pos = r.survey.positions_i()
    np.testing.assert_allclose(
        [[x["north_m"], x["east_m"], x["tvd_m"]] for x in rows[:-1]], pos, atol=2e-6
    )
    # the projected bit is near the true bit (S1 noise-free)
    bit = np.array([rows[-1]["north_m"], rows[-1]["east_m"], rows[-1]["tvd_m"]])
    assert np.linalg.norm(bit - r.true_path_i[-1]) < 0.02
    # DLS of the last real interval from its two stations
    a, b = rows[-3], rows[-2]
    t1 = _t(a)
    t2 = _t(b)
    beta = math.degrees(math.acos(max(-1.0, min(1.0, float(t1 @ t2)))))
    assert b["dls_deg_m"] == pytest.approx(beta / (b["md_m"] - a["md_m"]), rel=1e-3, abs=1e-3)


def _t(row):
    i, a = math.radians(row["inclination_deg"]), math.radians(row["azimuth_deg"])
    return np.array([math.sin(i) * math.cos(a), math.sin(i) * math.sin(a), math.cos(i)])


def test_survey_csv_from_a_run_so_far_and_without_surveys():
    twin = Twin(_scenario("s1-simple", None))
    record = RunRecorder(twin.info)
    header, rows = parse_survey_csv(survey_csv_text(record.result()))
    assert "no history" in header["source"]
    assert [x["kind"] for x in rows] == ["survey", "projected"]
    # a run with surveys off: the estimator's hole direction every 2.5 cm of MD
    record.extend(twin.step() for _ in range(1800))
    header, rows = parse_survey_csv(survey_csv_text(record.result()))
    assert "estimator" in header["source"]
    gaps = np.diff([x["md_m"] for x in rows[:-1]])
    assert len(gaps) >= 2 and np.all(np.abs(gaps[1:] - DEFAULT_SURVEY_INTERVAL_M) < 2e-3)
