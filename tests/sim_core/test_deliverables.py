"""Deliverables (SPEC §13): the definitive survey CSV and the end-of-well HTML report."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, load_scenario
from sim_core.deliverables import (
    end_of_well_html,
    survey_csv_text,
    write_report,
    write_survey,
)
from sim_core.record import RunRecorder
from sim_core.report import write_outputs
from sim_core.survey import read_survey_csv
from sim_core.twin import Twin
from tests.conftest import SCENARIOS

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


@cache
def surveyed_run():
    return Twin(_scenario("s1-simple", DEFAULT_SURVEY_INTERVAL_M)).run()


def _parse(text: str, tmp_path):
    p = tmp_path / "s.csv"
    p.write_text(text)
    return read_survey_csv(p)


def test_survey_csv_from_a_surveyed_run(tmp_path):
    r = surveyed_run()
    header, rows = _parse(survey_csv_text(r), tmp_path)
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


def test_survey_csv_from_a_run_so_far_and_without_surveys(tmp_path):
    twin = Twin(_scenario("s1-simple", None))
    record = RunRecorder(twin.info)
    header, rows = _parse(survey_csv_text(record.result()), tmp_path)
    assert "no history" in header["source"]
    assert [x["kind"] for x in rows] == ["survey", "projected"]
    # a run with surveys off: the estimator's hole direction every 2.5 cm of MD
    record.extend(twin.step() for _ in range(1800))
    header, rows = _parse(survey_csv_text(record.result()), tmp_path)
    assert "estimator" in header["source"]
    gaps = np.diff([x["md_m"] for x in rows[:-1]])
    assert len(gaps) >= 2 and np.all(np.abs(gaps[1:] - DEFAULT_SURVEY_INTERVAL_M) < 2e-3)
    path = write_survey(record.result(), tmp_path / "live.csv")
    assert path.read_text().startswith("# well_centre_reference")


def test_end_of_well_report_has_every_section(tmp_path):
    r = surveyed_run()
    page = end_of_well_html(r)
    assert page.startswith("<!doctype html>") and page.rstrip().endswith("</html>")
    for text in (
        "End-of-well report",
        "Scores",
        "Guidance when the bit reached each target",
        "Plots",
        "Time in each state",
        "Definitive survey",
        "Events",
        "SURVEY",
        "projected",
    ):
        assert text in page, text
    assert page.count("data:image/png;base64,") == 3  # path, drilling, survey
    s = r.summary
    assert f"{100 * s['score_actual']:.2f}" in page
    for t in s["transitions"]:
        assert t["to"] in page
    p = write_report(r, tmp_path / "r.html")
    assert p.read_text(encoding="utf-8") == page


def test_write_outputs_writes_the_deliverables(tmp_path):
    r = surveyed_run()
    files = write_outputs(r, tmp_path, plots=False)
    names = {f.name for f in files}
    assert {"survey.csv", "report.html", "summary.json", "timeseries.csv"} <= names
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == 3
    g = r.summary["guidance_at_targets"]
    assert [e["target"] for e in g] == [0, 1, 2]
    later = g[0]["estimate"][1]
    assert later["bha_dls_deg_m"] == pytest.approx(r.summary["bha_dls_deg_m"])
    assert {"estimate", "truth", "survey"} <= set(g[-1])
