"""Writing a run's files into one directory: summary.json, the Frame time series
(timeseries.csv), scenario.json, the PNG plots, the definitive survey (survey.csv) and the
end-of-well report (report.html)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from server.outputs.end_of_well import write_report
from server.outputs.plots import write_plots
from server.outputs.survey_files import write_survey
from sim_core.config import Scenario
from sim_core.record import RunResult
from sim_core.telemetry import frame_columns


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dump_json(obj, path: Path) -> None:
    """JSON with numpy scalars and arrays converted."""
    path.write_text(json.dumps(obj, indent=2, default=_json_default))


def write_timeseries_csv(rows: list[dict], path: Path) -> None:
    """Every Frame field, one row per tick (flattened by `telemetry.flatten`; the columns are
    the union over the rows: event and guidance columns are empty where a tick has none)."""
    if not rows:
        path.write_text("")
        return
    fields = frame_columns(rows)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        w.writerows([r.get(k, "") for k in fields] for r in rows)


def write_outputs(
    result: RunResult, out: Path, plots: bool = True, scenario: Scenario | None = None
) -> list[Path]:
    """Write summary.json, timeseries.csv, scenario.json (with `scenario`), the PNG plots (with
    `plots`), survey.csv and report.html into `out`; returns the files in that order."""
    out.mkdir(parents=True, exist_ok=True)
    files = []
    p = out / "summary.json"
    dump_json(result.summary, p)
    files.append(p)
    p = out / "timeseries.csv"
    write_timeseries_csv(result.rows, p)
    files.append(p)
    if scenario is not None:
        p = out / "scenario.json"
        p.write_text(scenario.model_dump_json(indent=2))
        files.append(p)
    if plots:
        files.extend(write_plots(result, out))
    files.append(write_survey(result, out / "survey.csv"))
    files.append(write_report(result, out / "report.html", plot_dir=out if plots else None))
    return files
