"""The definitive survey as a file (SPEC §13): survey.csv, written and read back.

The text itself (header lines, one row a station, the projection to the bit) is made in the core
(`sim_core.survey.survey_csv_string`, `sim_core.deliverables.survey_csv_text`); this module only
puts it on disk and reads it back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from sim_core.deliverables import survey_csv_text
from sim_core.record import RunResult
from sim_core.survey import SurveyStation, parse_survey_csv, survey_csv_string


def write_survey(run: RunResult, path: str | Path) -> Path:
    """Write the definitive survey of a run (finished or so far) to `path`."""
    path = Path(path)
    path.write_text(survey_csv_text(run))
    return path


def write_survey_csv(
    path: str | Path,
    stations: Sequence[SurveyStation],
    header: Mapping[str, object],
    projected: SurveyStation | None = None,
    start_i: Sequence[float] = (0.0, 0.0, 0.0),
) -> Path:
    """Write `survey_csv_string(stations, header, projected, start_i)` to `path`."""
    path = Path(path)
    path.write_text(survey_csv_string(stations, header, projected, start_i))
    return path


def read_survey_csv(path: str | Path) -> tuple[dict[str, str], list[dict]]:
    """Read a file written by `write_survey` or `write_survey_csv` → (header, rows with floats)."""
    return parse_survey_csv(Path(path).read_text())
