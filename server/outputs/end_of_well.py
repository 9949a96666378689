"""The end-of-well report of a run (SPEC §13): one self-contained HTML file, plots inlined as PNG.

Outcome, scores and per-target misses, the probability of hitting each target (and, in
simulation, whether it came true), the guidance when the bit reached each target's depth, the
plots (well path in 3-D, plan and section view; drilling curves; survey: inclination, azimuth and
DLS against MD), the time in each state, the survey table with its quality figures, and the
events (supervisor transitions with reasons, scenario events).

    end_of_well_html(result, plot_dir=None) -> str   result: a RunResult
    write_report(result, path, plot_dir=None) -> Path
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

import numpy as np

from server.outputs.plots import plot_drilling, plot_path
from sim_core.deliverables import survey_stations
from sim_core.record import RunResult
from sim_core.survey import survey_table
from sim_core.survey_mode import SurveyRecord


# ----------------------------------------------------------------------------- the report
def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _img(b64: str, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}">'


def _path_plots(result: RunResult, plot_dir: Path | None = None) -> list[str]:
    """The well-path and drilling plots; the PNGs already in `plot_dir` when there."""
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
    md = [r["md_m"] for r in rows]
    from matplotlib.figure import Figure  # a slow import: only when drawing

    fig = Figure(figsize=(14, 3.8))
    axes = fig.subplots(1, 3)
    axes[0].plot(md, [r["inclination_deg"] for r in rows], "o-", ms=3)
    axes[0].set_ylabel("inclination (°)")
    axes[1].plot(md, [r["azimuth_deg"] for r in rows], "o-", ms=3)
    axes[1].set_ylabel("azimuth (°)")
    axes[2].bar(md, [r["dls_deg_m"] for r in rows], width=0.01)
    axes[2].set_ylabel("DLS (°/m)")
    for a in axes:
        a.set_xlabel("MD (m)")
        a.grid(True, alpha=0.3)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.14, top=0.97, wspace=0.25)
    b64 = _png(fig)
    return _img(b64, "survey: inclination, azimuth and DLS against MD")


def _f(v, fmt: str = "{:.4f}", none: str = "–") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return none
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return fmt.format(v)
    return html.escape(str(v))


def _dir(v, decimals: int = 1) -> str:
    """A direction (azimuth, tool face) in degrees in [0, 360) at `decimals`: 359.96 → 0.0."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{round(float(v), decimals) % 360.0:.{decimals}f}"


def _tool_face(rec: SurveyRecord) -> str:
    tf = rec.station.tool_face_rad
    deg = None if tf is None or math.isnan(tf) else math.degrees(tf)
    return _dir(deg, 0) + f" ({rec.tool_face_mode[0]})"


def _table(head: list[str], body: list[list], cls: str = "") -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in body)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>'


def _pm(std, fmt: str) -> str:
    """' ± 1.9' for a finite 1σ, '' otherwise."""
    if std is None or not math.isfinite(std):
        return ""
    return " ± " + fmt.format(std)


def _hit_section(s: dict, sc) -> list[str]:
    """The hit probability of each target (final at its depth, else the latest forecast) and,
    in simulation, whether it came true, with the NEES of the final bit position."""
    hits = s.get("hit_probability") or []
    if not hits:
        return []
    grade = s.get("self_grade") or {}
    radii = grade.get("radii_m") or (
        [sc.hit.scoring_radius_m, sc.hit.user_radius_m] if sc is not None else [None, None]
    )
    r_s, r_u = (_f(None if r is None else 1000 * r, "{:.1f}") for r in radii)
    actual = s.get("target_errors_actual")
    body = []
    for h in hits:
        k = h["index"]
        miss = None if not actual else actual[k]
        came = "" if miss is None or radii[0] is None else _f(miss <= radii[0])
        came_u = "" if miss is None or radii[1] is None else _f(miss <= radii[1])
        body.append(
            [
                str(k + 1),
                "at its depth" if h["at_depth"] else "forecast",
                _f(100 * h["probability"], "{:.0f}"),
                _f(100 * h["probability_user"], "{:.0f}"),
                _f(1000 * h["miss_m"], "{:.1f}"),
                _f(1000 * h["sigma_m"], "{:.1f}"),
                came,
                came_u,
                _f(None if miss is None else 1000 * miss, "{:.1f}"),
            ]
        )
    out = [
        "<h2>Hit probability</h2>",
        "<p class='note'>The probability that the hole passes within the scoring radius "
        f"({r_s} mm) and the user's radius ({r_u} mm) of each target: the estimate's "
        "covariance carried along the arc to the target, recorded as the estimated bit passed "
        "the target's depth. In simulation the truth says whether it came true.</p>",
        _table(
            [
                "target",
                "when",
                f"P ≤ {r_s} mm (%)",
                f"P ≤ {r_u} mm (%)",
                "forecast miss (mm)",
                "σ (mm)",
                f"true ≤ {r_s} mm",
                f"true ≤ {r_u} mm",
                "true miss (mm)",
            ],
            body,
            cls="hits",
        ),
    ]
    nees = grade.get("bit_position_nees")
    if nees is not None:
        lo, hi = grade["nees_band_95_one_run"]
        out.append(
            f"<p class='note'>Final bit position: estimated − true "
            f"{1000 * grade['bit_position_error_m']:.1f} mm, σ "
            f"{1000 * grade['bit_position_sigma_m']:.1f} mm; NEES {nees:.2f} (3 dof; a "
            f"consistent filter gives [{lo:.2f}, {hi:.2f}] 95 % of the time).</p>"
        )
    return out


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
                    "at depth"
                    if at
                    else _f(g["dls_required_deg_m"], "{:.1f}")
                    + _pm(g.get("dls_required_std_deg_m"), "{:.1f}"),
                    _f(g["bha_dls_deg_m"], "{:.1f}"),
                    "–" if at else _f(g["reachable"]),
                    _f(100 * g["distance_3d_m"], "{:.2f}"),
                    _f(100 * g["distance_across_m"], "{:.2f}"),
                    _f(100 * g["along_hole_m"], "{:.2f}"),
                    _dir(g["azimuth_to_target_deg"], 1),
                    _f(g["inclination_to_target_deg"], "{:.1f}"),
                    _dir(g["tool_face_deg"], 0)
                    + _pm(g.get("tool_face_std_deg"), "{:.0f}")
                    + f" ({g['tool_face_mode'][0]})",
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

    parts.extend(_hit_section(s, sc))

    # guidance
    g = s.get("guidance_at_targets") or []
    if g:
        parts.append("<h2>Guidance when the bit reached each target's depth</h2>")
        parts.append(
            "<p class='note'>From the estimate (what the rig knows), the truth (simulation) and "
            "the last survey projected to the bit; ± one standard deviation from the estimate's "
            "covariance. Tool face: (g) gravity, from high side; (m) magnetic, azimuth of the "
            "bend.</p>"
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
                _dir(r["azimuth_deg"], 2),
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
