"""The rig's definitive survey from a run (SPEC §13), as text; the files and the end-of-well
report are written at the edge (`server.outputs`).

API:

    survey_stations(run) -> (stations, projected, source)
    survey_csv_text(run) -> str           run: a RunResult (from Twin.run()) or a live Twin
    result_from_frames(twin, frames, wall_s=0.0) -> RunResult
                                          for a live session that kept its Frames: builds the
                                          RunResult the report needs (paths, rows, summary)

Definitive survey (CSV, `survey.survey_csv_string`): '#' header lines (well-centre reference,
magnetic declination, dip, total field, error model, units, the survey settings), then one row a
station: MD, inclination, azimuth, TVD, north, east, DLS (°/m and °/30 m), kind. The first row
is the tie-in (MD 0, vertical, at the well centre); the last is the station projected to the bit
(kind "projected"): minimum curvature from the last station to the estimated hole direction at
the bit. Positions by minimum curvature. The stations are the qualified survey stations when
the run took surveys (`operation.survey_interval_m`); when it did not, the file is built from
the estimator's hole direction sampled every DEFAULT_SURVEY_INTERVAL_M of MD while drilling, and
the header says so (`source`). A live Twin with surveys off has no history: only the tie-in and
the projection to the bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, Scenario
from sim_core.frames import inclination_azimuth, tangent_from_inclination_azimuth
from sim_core.survey import SurveyStation, survey_csv_string
from sim_core.survey_mode import SurveyLog
from sim_core.twin import RunResult, Twin

DRILLING_MODES = ("VERTICAL_DRILLING", "DIRECTIONAL_DRILLING")


# ----------------------------------------------------------------------------- what a run holds
def _parts(run: RunResult | Twin):
    """(scenario, survey log, rows or None, final hole MD, final hole tangent {I})."""
    if isinstance(run, Twin):
        est = run.estimator.estimate()
        t = run.hole_dir.unit
        return run.sc, run.survey_log, None, est.md_m, t
    rows = run.rows
    if rows:
        last = rows[-1]
        t = tangent_from_inclination_azimuth(last["est_inc_rad"], last["est_az_rad"])
        md = float(last["est_md_m"])
    else:
        t, md = np.array([0.0, 0.0, 1.0]), 0.0
    return run.scenario, run.survey, rows, md, t


def _stations_from_rows(rows: list[dict], interval_m: float) -> list[SurveyStation]:
    """The estimator's hole direction every `interval_m` of MD while drilling (surveys off)."""
    out: list[SurveyStation] = []
    nxt = interval_m
    for r in rows:
        if r["mode"] not in DRILLING_MODES:
            continue
        md = float(r["est_md_m"])
        if md >= nxt:
            out.append(
                SurveyStation(md, float(r["est_inc_rad"]), float(r["est_az_rad"]), t_s=r["t_s"])
            )
            while nxt <= md:
                nxt += interval_m
    return out


def survey_stations(run: RunResult | Twin) -> tuple[list[SurveyStation], SurveyStation, str]:
    """(stations from the tie-in on, the station projected to the bit, source description)."""
    sc, log, rows, md, t = _parts(run)
    log = log if log is not None else SurveyLog()
    if len(log):
        source = f"survey stations ({len(log)} qualified) taken in SURVEY mode"
        stations = log.stations()
    elif rows:
        source = (
            "no survey stations (surveys off): the estimator's hole direction every "
            f"{DEFAULT_SURVEY_INTERVAL_M * 100:.1f} cm of MD while drilling"
        )
        stations = [log.tie_in] + _stations_from_rows(rows, DEFAULT_SURVEY_INTERVAL_M)
    else:
        source = "no survey stations (surveys off) and no history: tie-in and bit only"
        stations = [log.tie_in]
    last = stations[-1]
    if md > last.md_m:
        inc, az = inclination_azimuth(t)
        projected = SurveyStation(md, inc, az)
    else:
        projected = SurveyStation(last.md_m, last.inclination_rad, last.azimuth_rad)
    return stations, projected, source


def _header(sc: Scenario | None, source: str, log: SurveyLog | None) -> dict:
    h: dict[str, object] = {
        "well_centre_reference": "north 0, east 0, TVD 0 where the bit first tagged the rock "
        "(the well centre); MD and TVD from the rock surface (no rig-floor elevation given)",
        "azimuth_reference": "north of the twin's frame {I} (x axis)",
        "error_model": "none (simulated IMU; accelerometer bias corrected with the EKF's bias "
        "estimate; no ISCWSA error model)",
        "method": "minimum curvature",
        "tie_in": "MD 0 m, inclination 0, azimuth 0 at the well centre",
        "projection_to_bit": "minimum curvature from the last station to the estimated hole "
        "direction at the bit",
        "source": source,
    }
    if sc is not None:
        nz = sc.noise
        h["magnetic_declination_deg"] = nz.magnetic_declination_deg
        h["dip_deg"] = nz.magnetic_dip_deg
        h["total_field_nT"] = nz.magnetic_total_field_nt
        h["scenario"] = sc.name
        h["seed"] = sc.seed
        h["survey_interval_m"] = sc.operation.survey_interval_m
    if log is not None and log.records:
        h["sensor_offset_m"] = log.records[-1].sensor_offset_m
    return h


def survey_csv_text(run: RunResult | Twin) -> str:
    """The definitive survey of a run (or of a live twin so far) as CSV text."""
    stations, projected, source = survey_stations(run)
    sc, log, *_ = _parts(run)
    return survey_csv_string(stations, _header(sc, source, log), projected=projected)


# ----------------------------------------------------------------------------- from live frames
def result_from_frames(twin: Twin, frames: Sequence, wall_s: float = 0.0) -> RunResult:
    """A RunResult from the Frames a live session recorded (for the report)."""
    rows = [f.row() for f in frames]
    est = np.array([f.est_pos_i for f in frames]) if frames else np.zeros((0, 3))
    tru = [(f.truth["x_m"], f.truth["y_m"], f.truth["z_m"]) for f in frames if f.truth is not None]
    tp = np.array(tru, dtype=float) if tru else np.zeros((0, 3))
    return RunResult(
        twin.summary(tp, est, wall_s), rows, twin.path, tp, est, twin.survey_log, twin.sc
    )
