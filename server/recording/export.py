"""The deliverables from a recording (simulated, mirrored or replayed alike).

- `drilling_timeseries.csv`: one row per Frame (10 Hz in simulation), D-WIS-style column names
  with units, `timestamp_utc_iso` in UTC ISO-8601 to the millisecond (the run's clock: the rig's
  for a connected rig, the start of the run plus the simulated time otherwise).
- `<well>_logs.las`: LAS 2.0 (lasio), depth-indexed on a 1 mm grid of the hole's measured depth,
  each depth taking the Frame at which the hole first reached it.
- `survey.csv` (the definitive survey, its header stating the error model) and `report.html`
  (the end-of-well report), from the run rebuilt out of the recorded Frames (`sim_core.record`)
  by the same writers as `drilltwin run`.
Flow, standpipe pressure and hook load are not measured on the miniature rig and are not written.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
from pathlib import Path

import numpy as np

from server.recording.store import Recording
from server.riglink.mapping import tool_faces
from sim_core.units import from_si

COLUMNS = (
    ("timestamp_utc_iso", "UTC, ISO-8601, ms"),
    ("time_s", "s since the run started"),
    ("state", "drilling state (supervisor mode)"),
    ("bit_depth_m", "bit measured depth, m"),
    ("hole_depth_m", "hole measured depth, m"),
    ("block_position_m", "hoisting position, up positive, m"),
    ("rpm", "top-drive speed, rpm"),
    ("rpm_setpoint", "top-drive speed command, rpm"),
    ("wob_kN", "weight on bit, kN"),
    ("torque_kNm", "top-drive torque, kN·m"),
    ("rop_mph", "rate of penetration, m/h"),
    ("inc_deg", "hole inclination (estimate), deg"),
    ("azi_deg", "hole azimuth (estimate), deg"),
    ("toolface_deg", "gravity tool face (IMU), deg; empty when vertical"),
    ("mag_toolface_deg", "magnetic tool face (IMU), deg"),
)


def iso_utc(utc_s: float) -> str:
    """UNIX seconds → `2026-05-14T13:57:00.123Z`."""
    t = dt.datetime.fromtimestamp(utc_s, tz=dt.UTC)
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _deg(rad: float) -> float:
    return from_si(rad, "deg")


def timeseries_row(t_s: float, utc_s: float, f) -> dict:
    _, _, gtf, mtf = tool_faces(f.imu_phi, f.imu_theta, f.imu_psi)
    return {
        "timestamp_utc_iso": iso_utc(utc_s),
        "time_s": round(t_s, 6),
        "state": f.mode,
        "bit_depth_m": f.est_bit_md_m,
        "hole_depth_m": f.est_md_m,
        "block_position_m": -f.hm_pos_m,
        "rpm": f.td_rpm,
        "rpm_setpoint": f.cmd_td_rpm,
        "wob_kN": from_si(f.wob_n, "kN"),
        "torque_kNm": from_si(f.td_torque_nm, "kN.m"),
        "rop_mph": from_si(f.est_rop_m_s, "m/h"),
        "inc_deg": _deg(f.est_inc_rad),
        "azi_deg": _deg(f.est_az_rad),
        "toolface_deg": "" if not math.isfinite(gtf) else _deg(gtf),
        "mag_toolface_deg": _deg(mtf),
    }


def write_timeseries(rec: Recording, path: Path, every_s: float = 0.0) -> int:
    """drilling_timeseries.csv; a row every `every_s` of run time (0: every Frame). Rows written."""
    n = 0
    last = -math.inf
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[c for c, _ in COLUMNS])
        w.writeheader()
        for t, utc, f in rec.frame_rows():
            if t - last < every_s - 1e-9:
                continue
            last = t
            w.writerow(timeseries_row(t, utc, f))
            n += 1
    return n


LAS_CURVES = (
    ("TIME", "s", "time since the run started"),
    ("BDEP", "m", "bit measured depth"),
    ("WOB", "kN", "weight on bit"),
    ("RPM", "rpm", "top-drive speed"),
    ("TORQ", "kN.m", "top-drive torque"),
    ("ROP", "m/h", "rate of penetration"),
    ("INC", "deg", "hole inclination"),
    ("AZI", "deg", "hole azimuth"),
)


def write_las(rec: Recording, path: Path, well: str, step_m: float = 0.001) -> int:
    """LAS 2.0 depth log; returns the number of depth samples (0: nothing drilled, no file)."""
    import lasio

    rows = []
    deepest = -math.inf
    for t, _, f in rec.frame_rows():
        if f.est_md_m > deepest + 1e-9:
            deepest = f.est_md_m
            rows.append(
                (
                    f.est_md_m,
                    t,
                    f.est_bit_md_m,
                    from_si(f.wob_n, "kN"),
                    f.td_rpm,
                    from_si(f.td_torque_nm, "kN.m"),
                    from_si(f.est_rop_m_s, "m/h"),
                    _deg(f.est_inc_rad),
                    _deg(f.est_az_rad),
                )
            )
    if len(rows) < 2:
        return 0
    a = np.array(rows)
    depth = np.arange(math.ceil(a[0, 0] / step_m) * step_m, a[-1, 0] + 1e-12, step_m)
    idx = np.clip(np.searchsorted(a[:, 0], depth - 1e-12), 0, len(a) - 1)
    las = lasio.LASFile()
    las.well["WELL"].value = well
    las.well["COMP"].value = "drilltwin"
    las.well["DATE"].value = iso_utc(rec.start_utc_s)
    las.other = "Depth index: hole measured depth from where the bit tagged rock (m)."
    las.append_curve("DEPT", depth, unit="m", descr="hole measured depth")
    for k, (mnem, unit, descr) in enumerate(LAS_CURVES):
        las.append_curve(mnem, a[idx, k + 1], unit=unit, descr=descr)
    with path.open("w") as fh:
        las.write(fh, version=2.0, STEP=step_m)
    return len(depth)


def export(rec: Recording, out: Path) -> list[Path]:
    """Write the deliverables of a recording into `out`; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    files = []
    p = out / "drilling_timeseries.csv"
    write_timeseries(rec, p)
    files.append(p)
    info = rec.info
    well = info.name if info is not None else str(rec.run.get("scenario") or rec.path.stem)
    p = out / f"{_safe(well)}_logs.las"
    if write_las(rec, p, well):
        files.append(p)
    if rec.info is not None:
        from server.outputs.end_of_well import write_report
        from server.outputs.survey_files import write_survey

        result = rec.result()
        files.append(write_survey(result, out / "survey.csv"))
        files.append(write_report(result, out / "report.html"))
    return files


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or "well"
