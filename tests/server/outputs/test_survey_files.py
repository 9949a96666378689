"""survey.csv on disk: written from stations, from a run or a run so far, and read back."""

from __future__ import annotations

import pytest

from server.outputs.survey_files import read_survey_csv, write_survey, write_survey_csv
from sim_core.deliverables import survey_csv_text
from sim_core.record import RunRecorder
from sim_core.survey import SurveyStation, parse_survey_csv, survey_csv_string
from sim_core.twin import Twin
from tests.conftest import _load, surveyed_run


def test_write_and_read_back_stations(tmp_path):
    stations = [SurveyStation(0.1 * k, 0.05 * k, 0.3) for k in range(5)]
    header = {"well_centre_reference": "rig floor", "dip_deg": 60.5}
    path = write_survey_csv(tmp_path / "s.csv", stations, header)
    assert path.read_text() == survey_csv_string(stations, header)
    head, rows = read_survey_csv(path)
    assert head["dip_deg"] == "60.5" and head["well_centre_reference"] == "rig floor"
    assert [r["md_m"] for r in rows] == pytest.approx([0.1 * k for k in range(5)])


def test_write_survey_of_a_run_and_of_a_run_so_far(tmp_path):
    r = surveyed_run()
    path = write_survey(r, tmp_path / "run.csv")
    assert path.read_text() == survey_csv_text(r)
    assert read_survey_csv(path) == parse_survey_csv(survey_csv_text(r))
    twin = Twin(_load("s1-simple"))
    so_far = RunRecorder(twin.info).extend(twin.step() for _ in range(50))
    path = write_survey(so_far.result(), tmp_path / "live.csv")
    assert path.read_text().startswith("# well_centre_reference")
