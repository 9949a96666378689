"""The rig's definitive survey from a run (SPEC §13), as text; the files and the end-of-well
report are written at the edge (`server.outputs`).

API:

    survey_stations(run) -> (stations, projected, source)
    survey_csv_text(run) -> str           run: a RunResult (a finished run, a live session's
                                          run so far, a recording: all from its Frames)

Definitive survey (CSV, `survey.survey_csv_string`): '#' header lines (well-centre reference,
magnetic declination, dip, total field, error model, units, the survey settings), then one row a
station: MD, inclination, azimuth, TVD, north, east, DLS (°/m and °/30 m), kind. The first row
is the tie-in (MD 0, vertical, at the well centre); the last is the station projected to the bit
(kind "projected"): minimum curvature from the last station to the estimated hole direction at
the bit. Positions by minimum curvature. The stations are the qualified survey stations when
the run took surveys (`operation.survey_interval_m`); when it did not, the file is built from
the estimator's hole direction sampled every DEFAULT_SURVEY_INTERVAL_M of MD while drilling, and
the header says so (`source`). A run with no Frames yet has only the tie-in.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, Scenario
from sim_core.frames import inclination_azimuth
from sim_core.record import RunResult, hole_tangent_i
from sim_core.supervisor import DRILLING_MODES
from sim_core.survey import SurveyStation, survey_csv_string
from sim_core.survey_mode import SurveyLog
from sim_core.telemetry import Frame


# ----------------------------------------------------------------------------- what a run holds
def _parts(run: RunResult):
    """(scenario, survey log, Frames, final hole MD, final hole tangent {I})."""
    frames = run.frames
    if frames:
        t, md = hole_tangent_i(frames[-1]), float(frames[-1].est_md_m)
    else:
        t, md = np.array([0.0, 0.0, 1.0]), 0.0
    return run.scenario, run.survey, frames, md, t


def _stations_from_frames(frames: Sequence[Frame], interval_m: float) -> list[SurveyStation]:
    """The estimator's hole direction every `interval_m` of MD while drilling (surveys off)."""
    out: list[SurveyStation] = []
    nxt = interval_m
    for f in frames:
        if f.mode not in DRILLING_MODES:
            continue
        md = float(f.est_md_m)
        if md >= nxt:
            out.append(SurveyStation(md, float(f.est_inc_rad), float(f.est_az_rad), t_s=f.t_s))
            while nxt <= md:
                nxt += interval_m
    return out


def survey_stations(run: RunResult) -> tuple[list[SurveyStation], SurveyStation, str]:
    """(stations from the tie-in on, the station projected to the bit, source description)."""
    sc, log, frames, md, t = _parts(run)
    log = log if log is not None else SurveyLog()
    if len(log):
        source = f"survey stations ({len(log)} qualified) taken in SURVEY mode"
        stations = log.stations()
    elif frames:
        source = (
            "no survey stations (surveys off): the estimator's hole direction every "
            f"{DEFAULT_SURVEY_INTERVAL_M * 100:.1f} cm of MD while drilling"
        )
        stations = [log.tie_in] + _stations_from_frames(frames, DEFAULT_SURVEY_INTERVAL_M)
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


def survey_csv_text(run: RunResult) -> str:
    """The definitive survey of a run (or of a live twin so far) as CSV text."""
    stations, projected, source = survey_stations(run)
    sc, log, *_ = _parts(run)
    return survey_csv_string(stations, _header(sc, source, log), projected=projected)
