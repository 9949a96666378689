"""Directional surveys → well path by the minimum-curvature method (SPEC §9, §13).

Frame {I}: x north, y east, z down (m), origin at the well centre where the bit first tags the
rock (or wherever `start_i` says). A survey station gives the measured depth (MD) along the hole,
the inclination (from vertical) and the azimuth (from north, clockwise seen from above).

Minimum curvature (the industry standard): between two stations with unit tangents t1, t2 the
hole is taken as the circular arc tangent to both. With the dogleg angle β = ∠(t1, t2) and the
ratio factor RF = (2/β)·tan(β/2) (→ 1 as β → 0),
    Δp = (ΔMD / 2)·RF·(t1 + t2),     DLS = β / ΔMD  (rad/m).
The method is exact for any path of constant curvature between the two stations.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sim_core.frames import inclination_azimuth, tangent_from_inclination_azimuth
from sim_core.guidance import bend_direction_from_tool_face

_SMALL_BETA = 1e-4  # below this the ratio factor uses its Taylor series


@dataclass(frozen=True)
class SurveyStation:
    """One survey station: MD (m), inclination and azimuth (rad); optional survey extras.

    tool_face_rad: tool face at the survey (rad), gravity_total: total gravity measured (m/s²,
    for survey qualification), t_s: time of the survey (s).
    """

    md_m: float
    inclination_rad: float
    azimuth_rad: float
    tool_face_rad: float | None = None
    gravity_total: float | None = None
    t_s: float | None = None

    @property
    def tangent_i(self) -> np.ndarray:
        """Unit hole tangent in {I}."""
        return tangent_from_inclination_azimuth(self.inclination_rad, self.azimuth_rad)


def _tangents(stations: Sequence[SurveyStation]) -> np.ndarray:
    return np.array([s.tangent_i for s in stations]).reshape(-1, 3)


def _dogleg(t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Angle between unit vectors (…, 3), robust at 0 and π: 2·atan2(|t2 − t1|, |t2 + t1|)."""
    return 2.0 * np.arctan2(np.linalg.norm(t2 - t1, axis=-1), np.linalg.norm(t2 + t1, axis=-1))


def ratio_factor(beta: np.ndarray) -> np.ndarray:
    """Minimum-curvature ratio factor RF = (2/β)·tan(β/2); 1 + β²/12 + β⁴/120 for small β."""
    b = np.asarray(beta, dtype=float)
    if np.any(b >= math.pi - 1e-9):
        raise ValueError("dogleg of 180°: minimum curvature has no arc between the stations")
    small = np.abs(b) < _SMALL_BETA
    safe = np.where(small, 1.0, b)
    rf = 2.0 / safe * np.tan(safe / 2.0)
    series = 1.0 + b**2 / 12.0 + b**4 / 120.0
    return np.where(small, series, rf)


def dogleg_angles(stations: Sequence[SurveyStation]) -> np.ndarray:
    """Dogleg angle β (rad) of each of the N − 1 intervals."""
    t = _tangents(stations)
    return _dogleg(t[:-1], t[1:])


def dls_rad_m(stations: Sequence[SurveyStation]) -> np.ndarray:
    """Dogleg severity β/ΔMD (rad/m) of each interval; 0 for a zero-length straight interval."""
    beta = dogleg_angles(stations)
    md = np.array([s.md_m for s in stations], dtype=float)
    dmd = np.diff(md)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(
            dmd > 0.0, beta / np.where(dmd > 0.0, dmd, 1.0), np.where(beta > 0, np.inf, 0.0)
        )
    return out


def minimum_curvature(
    stations: Sequence[SurveyStation], start_i: Sequence[float] = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """Positions (N, 3) in {I} of the stations, the first at `start_i`, by minimum curvature."""
    n = len(stations)
    pos = np.zeros((n, 3))
    pos[0] = np.asarray(start_i, dtype=float)
    if n < 2:
        return pos
    t = _tangents(stations)
    md = np.array([s.md_m for s in stations], dtype=float)
    dmd = np.diff(md)
    if np.any(dmd < 0.0):
        raise ValueError("survey stations must be in increasing measured depth")
    rf = ratio_factor(_dogleg(t[:-1], t[1:]))
    steps = (0.5 * dmd * rf)[:, None] * (t[:-1] + t[1:])
    pos[1:] = pos[0] + np.cumsum(steps, axis=0)
    return pos


def project_to_bit(
    last_station_pos: Sequence[float],
    inc: float,
    az: float,
    distance_m: float,
    dls_rad_m: float = 0.0,
    tool_face_rad: float = 0.0,
    tool_face_mode: str = "gravity",
) -> np.ndarray:
    """Position (3,) in {I} of the bit `distance_m` beyond the last survey station.

    Straight-line projection along (inc, az) by default. With `dls_rad_m` > 0 the hole is
    projected on a constant-curvature arc bending towards the tool face (`tool_face_mode`
    "gravity" or "magnetic", conventions of `sim_core.guidance`):
        p = p0 + sin(κs)/κ·t + (1 − cos κs)/κ·n.
    """
    p0 = np.asarray(last_station_pos, dtype=float)
    t = tangent_from_inclination_azimuth(inc, az)
    if dls_rad_m <= 0.0 or distance_m == 0.0:
        return p0 + distance_m * t
    n = bend_direction_from_tool_face(t, tool_face_rad, tool_face_mode)
    ks = dls_rad_m * distance_m
    return p0 + (math.sin(ks) / dls_rad_m) * t + ((1.0 - math.cos(ks)) / dls_rad_m) * n


def project_station_to_bit(
    last: SurveyStation,
    distance_m: float,
    dls_rad_m: float = 0.0,
    tool_face_rad: float = 0.0,
    tool_face_mode: str = "gravity",
) -> SurveyStation:
    """The station at the bit: MD + distance, and the tangent there (same arc as `project_to_bit`).

    Feeding it to `minimum_curvature` after `last` gives the same position as `project_to_bit`
    (minimum curvature is exact on a constant-curvature arc).
    """
    t = last.tangent_i
    if dls_rad_m > 0.0 and distance_m != 0.0:
        n = bend_direction_from_tool_face(t, tool_face_rad, tool_face_mode)
        ks = dls_rad_m * distance_m
        t = math.cos(ks) * t + math.sin(ks) * n
    inc, az = inclination_azimuth(t)
    return SurveyStation(md_m=last.md_m + distance_m, inclination_rad=inc, azimuth_rad=az)


SURVEY_COLUMNS = (
    "md_m",
    "inclination_deg",
    "azimuth_deg",
    "tvd_m",
    "north_m",
    "east_m",
    "dls_deg_m",
    "dls_deg_30m",
    "kind",
)


def survey_table(
    stations: Sequence[SurveyStation],
    start_i: Sequence[float] = (0.0, 0.0, 0.0),
    n_projected: int = 0,
) -> list[dict]:
    """Rows (dicts keyed by `SURVEY_COLUMNS`) of the survey.

    DLS of a row is that of the interval ending at the station (0 at the first), in °/m and
    °/30 m. TVD, north, east are z, x, y in {I} (m). The last `n_projected` rows are marked
    kind "projected" (e.g. the station projected to the bit), the others "survey".
    """
    pos = minimum_curvature(stations, start_i)
    dls = np.concatenate([[0.0], dls_rad_m(stations)]) if len(stations) else np.zeros(0)
    rows = []
    n = len(stations)
    for k, (s, p, d) in enumerate(zip(stations, pos, dls, strict=True)):
        deg_m = math.degrees(float(d))
        rows.append(
            {
                "md_m": float(s.md_m),
                "inclination_deg": math.degrees(s.inclination_rad),
                "azimuth_deg": math.degrees(s.azimuth_rad) % 360.0,
                "tvd_m": float(p[2]),
                "north_m": float(p[0]),
                "east_m": float(p[1]),
                "dls_deg_m": deg_m,
                "dls_deg_30m": 30.0 * deg_m,
                "kind": "projected" if k >= n - n_projected else "survey",
            }
        )
    return rows


HEADER_DEFAULTS = {
    "well_centre_reference": "not given",
    "magnetic_declination_deg": "not given",
    "dip_deg": "not given",
    "total_field_nT": "not given",
    "error_model": "not given",
    "units": "md, tvd, north, east in m; inclination, azimuth in deg; dls in deg/m and deg/30m",
}


def survey_csv_string(
    stations: Sequence[SurveyStation],
    header: Mapping[str, object],
    projected: SurveyStation | None = None,
    start_i: Sequence[float] = (0.0, 0.0, 0.0),
) -> str:
    """The definitive survey as CSV text (SPEC §13).

    '#'-prefixed `key: value` lines first: the keys of `HEADER_DEFAULTS` (well-centre reference,
    magnetic declination, dip, total field, error model, units; "not given" unless in `header`),
    then any other `header` entries. Then the columns of `SURVEY_COLUMNS`, one row a station; an
    optional last station `projected` to the bit is flagged kind "projected".
    """
    all_stations = list(stations) + ([projected] if projected is not None else [])
    rows = survey_table(all_stations, start_i, n_projected=1 if projected is not None else 0)
    meta = dict(HEADER_DEFAULTS)
    meta.update({str(k): v for k, v in header.items()})
    f = io.StringIO(newline="")
    for k, v in meta.items():
        f.write(f"# {k}: {v}\n")
    w = csv.DictWriter(f, fieldnames=list(SURVEY_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    return f.getvalue()


def parse_survey_csv(text: str) -> tuple[dict[str, str], list[dict]]:
    """Parse the text `survey_csv_string` makes → (header dict, rows with floats but `kind`)."""
    header: dict[str, str] = {}
    lines = []
    for line in text.splitlines():
        if line.startswith("#"):
            k, _, v = line[1:].partition(":")
            header[k.strip()] = v.strip()
        elif line.strip():
            lines.append(line)
    rows = []
    for r in csv.DictReader(lines):
        rows.append({k: (v if k == "kind" else float(v)) for k, v in r.items()})
    return header, rows
