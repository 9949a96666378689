"""The rig's deliverables from a run (SPEC §13): the definitive survey and the end-of-well report.

API (the CLI writes both; the service offers them for download):

    survey_csv_text(run) -> str           run: a RunResult (a finished run, a live session's
    write_survey(run, path) -> Path                 run so far, a recording: all from Frames)
    end_of_well_html(result, plot_dir=None) -> str
    write_report(result, path, plot_dir=None) -> Path

Definitive survey (CSV, `survey.survey_csv_string`): '#' header lines (well-centre reference,
magnetic declination, dip, total field, error model, units, the survey settings), then one row a
station: MD, inclination, azimuth, TVD, north, east, DLS (°/m and °/30 m), kind. The first row
is the tie-in (MD 0, vertical, at the well centre); the last is the station projected to the bit
(kind "projected"): minimum curvature from the last station to the estimated hole direction at
the bit. Positions by minimum curvature. The stations are the qualified survey stations when
the run took surveys (`operation.survey_interval_m`); when it did not, the file is built from
the estimator's hole direction sampled every DEFAULT_SURVEY_INTERVAL_M of MD while drilling, and
the header says so (`source`). A run with no Frames yet has only the tie-in.

End-of-well report (one self-contained HTML file, plots inlined as PNG): outcome, scores and
per-target misses, the guidance when the bit reached each target's depth, the plots (well path
in 3-D, plan and section view; drilling curves; survey: inclination, azimuth and DLS against MD),
the time in each state, the survey table with its quality figures, and the events (supervisor
transitions with reasons, scenario events).
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sim_core.config import DEFAULT_SURVEY_INTERVAL_M, Scenario
from sim_core.frames import inclination_azimuth
from sim_core.record import RunResult, hole_tangent_i
from sim_core.supervisor import DRILLING_MODES
from sim_core.survey import SurveyStation, survey_csv_string, survey_table
from sim_core.survey_mode import SurveyLog, SurveyRecord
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


def write_survey(run: RunResult, path: str | Path) -> Path:
    """Write `survey_csv_text(run)` to `path`."""
    path = Path(path)
    path.write_text(survey_csv_text(run))
    return path


# ----------------------------------------------------------------------------- the report
def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _img(b64: str, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}">'


def _path_plots(result: RunResult, plot_dir: Path | None = None) -> list[str]:
    """The well-path and drilling plots; the PNGs already in `plot_dir` when there."""
    from sim_core.plots import plot_drilling, plot_path

    if plot_dir is not None:
        pngs = [Path(plot_dir) / "path.png", Path(plot_dir) / "drilling.png"]
        if all(p.exists() for p in pngs):
            return [
                _img(base64.b64encode(p.read_bytes()).decode("ascii"), alt)
                for p, alt in zip(
                    pngs, ("well path: 3-D, plan, section", "drilling curves"), strict=True
                )
            ]
    targets = np.asarray(result.summary.get("targets") or np.zeros((0, 3)), dtype=float)
    buf = io.BytesIO()
    plot_path(result, buf, targets)
    out = [_img(base64.b64encode(buf.getvalue()).decode("ascii"), "well path: 3-D, plan, section")]
    if result.frames:
        buf = io.BytesIO()
        plot_drilling(result, buf)
        out.append(_img(base64.b64encode(buf.getvalue()).decode("ascii"), "drilling curves"))
    return out


def _survey_plot(rows: list[dict]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    md = [r["md_m"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    axes[0].plot(md, [r["inclination_deg"] for r in rows], "o-", ms=3)
    axes[0].set_ylabel("inclination (°)")
    axes[1].plot(md, [r["azimuth_deg"] for r in rows], "o-", ms=3)
    axes[1].set_ylabel("azimuth (°)")
    axes[2].bar(md, [r["dls_deg_m"] for r in rows], width=0.01)
    axes[2].set_ylabel("DLS (°/m)")
    for a in axes:
        a.set_xlabel("MD (m)")
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    b64 = _png(fig)
    plt.close(fig)
    return _img(b64, "survey: inclination, azimuth and DLS against MD")


def _f(v, fmt: str = "{:.4f}", none: str = "–") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return none
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return fmt.format(v)
    return html.escape(str(v))


def _tool_face(rec: SurveyRecord) -> str:
    tf = rec.station.tool_face_rad
    deg = None if tf is None or math.isnan(tf) else math.degrees(tf)
    return _f(deg, "{:.0f}") + f" ({rec.tool_face_mode[0]})"


def _table(head: list[str], body: list[list], cls: str = "") -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in body)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>'


def _guidance_rows(entry: dict) -> list[list]:
    out = []
    for src in ("estimate", "truth", "survey"):
        for g in entry.get(src) or []:
            at = g["index"] == entry["target"]  # the bit is at this target's depth
            out.append(
                [
                    str(entry["target"] + 1),
                    _f(entry["md_m"], "{:.3f}"),
                    src,
                    str(g["index"] + 1),
                    "at depth" if at else _f(g["dls_required_deg_m"], "{:.1f}"),
                    _f(g["bha_dls_deg_m"], "{:.1f}"),
                    "–" if at else _f(g["reachable"]),
                    _f(100 * g["distance_3d_m"], "{:.2f}"),
                    _f(100 * g["distance_across_m"], "{:.2f}"),
                    _f(100 * g["along_hole_m"], "{:.2f}"),
                    _f(g["azimuth_to_target_deg"], "{:.1f}"),
                    _f(g["inclination_to_target_deg"], "{:.1f}"),
                    _f(g["tool_face_deg"], "{:.0f}") + f" ({g['tool_face_mode'][0]})",
                ]
            )
    return out


_CSS = """
body{font-family:system-ui,sans-serif;margin:2em;color:#222;max-width:1400px}
h1{font-size:1.5em}h2{font-size:1.15em;border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
td,th{border:1px solid #ddd;padding:2px 6px;text-align:right}th{background:#f3f3f3}
td:first-child,th:first-child{text-align:left}.ok{color:#070}.bad{color:#b00}
img{max-width:100%;display:block;margin:.5em 0}p.note{font-size:.85em;color:#555}
"""


def end_of_well_html(result: RunResult, plot_dir: str | Path | None = None) -> str:
    """The end-of-well report of a finished run (one self-contained HTML page).

    `plot_dir`: a directory holding this run's path.png and drilling.png (as `drilltwin run`
    writes them) to embed instead of drawing them again.
    """
    s = result.summary
    sc = result.scenario
    esc = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>End-of-well report – {esc(str(s['scenario']))}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>End-of-well report: {esc(str(s['scenario']))} (seed {s['seed']})</h1>",
    ]
    ok = s["finished"]
    parts.append(
        f"<p class='{'ok' if ok else 'bad'}'>"
        + ("Finished" if ok else f"Not finished ({esc(str(s['final_mode']))})")
        + f" after {s['sim_time_s']:.1f} s simulated; safety sequences {s['safety_sequences']}, "
        f"solver fallbacks {s['fallbacks']}.</p>"
    )
    if sc is not None and sc.description:
        parts.append(f"<p>{esc(sc.description)}</p>")
    parts.append(
        f"<p>Controller {esc(str(s['controller']))} ({esc(str(s['steering']))}), path "
        f"{esc(str(s['path_method']))}, bent angle {s['bent_angle_deg']:.2f}° "
        f"(BHA DLS {s['bha_dls_deg_m']:.1f} °/m).</p>"
    )

    # scores
    parts.append("<h2>Scores</h2>")
    sa, se = s.get("score_actual"), s.get("score_estimated")
    parts.append(
        _table(
            ["score (sum of misses)", "actual (cm)", "estimated (cm)"],
            [["total", _f(None if sa is None else 100 * sa, "{:.2f}"), _f(100 * se, "{:.2f}")]],
        )
    )
    n = len(s["target_errors_estimated"])
    ea = s.get("target_errors_actual") or [None] * n
    hm = s.get("horizontal_miss_at_tvd_actual") or [None] * n
    body = []
    for i, (tgt, a, e, h) in enumerate(
        zip(s["targets"], ea, s["target_errors_estimated"], hm, strict=False)
    ):
        body.append(
            [
                str(i + 1),
                ", ".join(f"{c:.3f}" for c in tgt),
                _f(None if a is None else 100 * a, "{:.2f}"),
                _f(100 * e, "{:.2f}"),
                _f(None if h is None else 100 * h, "{:.2f}"),
            ]
        )
    parts.append(
        _table(
            [
                "target",
                "N, E, TVD (m)",
                "miss actual (cm)",
                "miss estimated (cm)",
                "horizontal at TVD (cm)",
            ],
            body,
        )
    )

    # guidance
    g = s.get("guidance_at_targets") or []
    if g:
        parts.append("<h2>Guidance when the bit reached each target's depth</h2>")
        parts.append(
            "<p class='note'>From the estimate (what the rig knows), the truth (simulation) and "
            "the last survey projected to the bit. Tool face: (g) gravity, from high side; (m) "
            "magnetic, azimuth of the bend.</p>"
        )
        rows = [r for e in g for r in _guidance_rows(e)]
        parts.append(
            _table(
                [
                    "at target",
                    "MD (m)",
                    "from",
                    "to target",
                    "DLS req (°/m)",
                    "BHA (°/m)",
                    "reachable",
                    "3-D (cm)",
                    "across (cm)",
                    "along (cm)",
                    "azimuth (°)",
                    "inclination (°)",
                    "tool face (°)",
                ],
                rows,
            )
        )

    # plots
    parts.append("<h2>Plots</h2>")
    parts.extend(_path_plots(result, None if plot_dir is None else Path(plot_dir)))
    stations, projected, source = survey_stations(result)
    srows = survey_table(stations + [projected], n_projected=1)
    if len(srows) > 2:
        parts.append(_survey_plot(srows))

    # state durations
    parts.append("<h2>Time in each state</h2>")
    dur = s["state_durations"]
    parts.append(
        _table(["state", "time (s)"], [[esc(k), f"{v:.1f}"] for k, v in dur.items() if v > 0])
    )

    # survey
    parts.append("<h2>Definitive survey</h2>")
    parts.append(f"<p class='note'>{esc(source)}. Minimum curvature from the tie-in.</p>")
    qc: dict[float, SurveyRecord] = {}
    if result.survey is not None:
        qc = {r.station.md_m: r for r in result.survey.definitive()}
    body = []
    for r in srows:
        rec = qc.get(r["md_m"])
        body.append(
            [
                f"{r['md_m']:.4f}",
                f"{r['inclination_deg']:.2f}",
                f"{r['azimuth_deg']:.2f}",
                f"{r['tvd_m']:.4f}",
                f"{r['north_m']:.4f}",
                f"{r['east_m']:.4f}",
                f"{r['dls_deg_m']:.2f}",
                esc(r["kind"]),
                "" if rec is None else _tool_face(rec),
                "" if rec is None else f"{rec.n_samples}",
                ""
                if rec is None
                else f"{math.degrees(max(rec.theta_std_rad, rec.psi_std_rad)):.2f}",
                "" if rec is None else _f(rec.gravity_total_m_s2, "{:.3f}"),
                "" if rec is None else _f(rec.qualified),
            ]
        )
    parts.append(
        _table(
            [
                "MD (m)",
                "inc (°)",
                "azi (°)",
                "TVD (m)",
                "north (m)",
                "east (m)",
                "DLS (°/m)",
                "kind",
                "tool face (°)",
                "samples",
                "IMU std (°)",
                "gravity total (m/s²)",
                "qualified",
            ],
            body,
        )
    )
    sv = s.get("survey") or {}
    if sv.get("taken"):
        parts.append(
            f"<p class='note'>{sv['taken']} surveys taken, {sv['failed_qc']} failed quality "
            f"control, {sv['retakes']} re-measured; sensor {100 * sv['sensor_offset_m']:.2f} cm "
            "behind the bit."
            + (
                f" Survey projection to the bit at total depth is "
                f"{100 * sv['bit_error_actual_m']:.2f} cm from the true bit."
                if sv.get("bit_error_actual_m") is not None
                else ""
            )
            + "</p>"
        )

    # events
    parts.append("<h2>Events</h2>")
    if sc is not None and sc.events:
        parts.append(
            _table(
                ["scenario event", "at time (s)", "at depth (m)", "duration (s)"],
                [
                    [
                        esc(e.action),
                        _f(e.at_time_s, "{:.1f}"),
                        _f(e.at_depth_m, "{:.3f}"),
                        _f(e.duration_s, "{:.1f}"),
                    ]
                    for e in sc.events
                ],
            )
        )
    parts.append(
        _table(
            ["t (s)", "from", "to", "reason"],
            [
                [f"{t['t']:.1f}", esc(t["from"]), esc(t["to"]), esc(t["reason"])]
                for t in s["transitions"]
            ],
        )
    )
    for w in s.get("path_warnings") or []:
        parts.append(f"<p class='bad'>path warning: {esc(w)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(result: RunResult, path: str | Path, plot_dir: str | Path | None = None) -> Path:
    """Write `end_of_well_html(result, plot_dir)` to `path`."""
    path = Path(path)
    path.write_text(end_of_well_html(result, plot_dir), encoding="utf-8")
    return path
