"""Alarms and the tool-face dial for the rig floor, derived from a Frame (the page computes nothing).

Pure functions of the latest Frame, the scenario's limits and the session's flags. The pipe's
limits (buckling, twist-off at the estimated bit's horizontal displacement) come from the
scenario's `drillstring`; the loads from the Frame's measurements.
"""

from __future__ import annotations

import math

from sim_core.config import Scenario, drillstring_limits
from sim_core.frames import BEND_BODY, rot_i_body, tangent_from_inclination_azimuth
from sim_core.guidance import tool_face_gravity, tool_face_magnetic
from sim_core.mechanics import LoadCheck, horizontal_displacement_m
from sim_core.supervisor import DRILLING_MODES
from sim_core.telemetry import Frame


def alarm(level: str, code: str, message: str) -> dict:
    """One rig-floor alarm as the page and the feed carry it (level: alarm, warning or info)."""
    return {"level": level, "code": code, "message": message}


def next_guidance(frame: Frame):
    """The first target still ahead of the bit, or None."""
    return next((g for g in frame.guidance if g.remaining), None)


def tool_face(frame: Frame) -> dict | None:
    """Current tool face of the bend and the one the next target needs, in the same convention."""
    g = next_guidance(frame)
    mode = g.tool_face_mode if g is not None else "magnetic"
    phi, theta, psi = (float(a) for a in frame.est_euler)
    bend_i = rot_i_body(phi, theta, psi) @ BEND_BODY
    if mode == "gravity":
        t_i = tangent_from_inclination_azimuth(frame.est_inc_rad, frame.est_az_rad)
        now = tool_face_gravity(t_i, bend_i)
        if math.isnan(now):
            mode, now = "magnetic", tool_face_magnetic(bend_i)
    else:
        now = tool_face_magnetic(bend_i)
    if g is None:
        required = math.nan
    elif mode == g.tool_face_mode:
        required = g.tool_face_rad
    else:
        required = g.tool_face_magnetic_rad
    return {
        "mode": mode,
        "current_rad": now if math.isfinite(now) else None,
        "required_rad": required if math.isfinite(required) else None,
        "target_index": None if g is None else g.index,
    }


SHADOW_LABELS = {"wob": "WOB", "inc": "inclination", "az": "azimuth", "depth": "depth"}


def shadow_thresholds(sc: Scenario) -> dict[str, dict]:
    """Shadow mode's thresholds in display units (the alarm reads each residual's mean)."""
    c = sc.shadow
    return {
        "wob": {"threshold": c.wob_threshold_n, "unit": "N"},
        "inc": {"threshold": c.inc_threshold_deg, "unit": "°"},
        "az": {"threshold": c.az_threshold_deg, "unit": "° × sin(inc)"},
        "depth": {"threshold": c.depth_threshold_m * 100.0, "unit": "cm"},
        "window_s": c.window_s,
        "horizon_s": c.horizon_s,
    }


def shadow_alarms(frame: Frame, sc: Scenario) -> list[dict]:
    """One alarm per residual past its threshold: model mismatch or a sensor fault."""
    sh = frame.shadow
    if sh is None:
        return []
    lim = shadow_thresholds(sc)
    now = {
        "wob": sh.mean_wob_n,
        "inc": math.degrees(sh.mean_inc_rad),
        "az": math.degrees(sh.mean_az_rad) * math.sin(sh.pred_inc_rad),
        "depth": sh.mean_depth_m * 100.0,
    }
    return [
        alarm(
            "alarm",
            f"shadow_{k}",
            f"model mismatch or sensor fault: {SHADOW_LABELS[k]} residual "
            f"{now[k]:+.3g} {lim[k]['unit']} (mean over {lim['window_s']:g} s) past "
            f"{lim[k]['threshold']:g}",
        )
        for k in sh.alarms
    ]


def pipe_load_checks(frame: Frame, sc: Scenario) -> tuple[LoadCheck, LoadCheck]:
    """The Frame's measured WOB and TD torque against the pipe's buckling and twist-off limits
    (twist-off at the estimated bit's horizontal displacement)."""
    h = horizontal_displacement_m(frame.est_pos_i)
    return drillstring_limits(sc).checks(frame.wob_n, frame.td_torque_nm, h)


def alarms(
    frame: Frame | None,
    sc: Scenario,
    *,
    run_state: str,
    safety_reason: str | None,
    jam_pending: bool,
    behind: bool,
    speed: float,
    achieved_speed: float,
    error: str | None,
    building: str | None = None,
    build_error: str | None = None,
) -> list[dict]:
    """What the rig floor must notice now, most severe first."""
    out: list[dict] = []

    def add(level: str, code: str, message: str) -> None:
        out.append(alarm(level, code, message))

    if error:
        add("alarm", "error", f"twin stopped: {error}")
    if frame is not None:
        op = sc.operation
        if frame.mode == "ABORTED":
            add("alarm", "aborted", f"operation aborted: {frame.reason}")
        if safety_reason:
            add("alarm", "safety", f"safety sequence: {safety_reason.removeprefix('safety: ')}")
        if frame.mode in DRILLING_MODES and frame.wob_n > op.wob_limit_n:
            add("alarm", "wob_limit", f"WOB {frame.wob_n:.0f} N > limit {op.wob_limit_n:.0f} N")
        if frame.mode in DRILLING_MODES and abs(frame.td_torque_nm) > op.torque_limit_nm:
            add(
                "alarm",
                "torque_limit",
                f"TD torque {frame.td_torque_nm:.2f} N·m > limit {op.torque_limit_nm:.1f} N·m",
            )
        near = sc.drillstring.alarm_fraction
        pipe = pipe_load_checks(frame, sc)
        for c in pipe:
            if c.exceeded:
                add("alarm", f"{c.code}_limit", c.message())
        for c in pipe:
            if not c.exceeded and c.ratio >= near:
                add("warning", f"{c.code}_near", c.message())
        if jam_pending:
            add("warning", "jam", "jam drilling: motor stalled, waiting for the supervisor")
        g = next_guidance(frame)
        if g is not None and frame.phase == "directional" and not g.reachable:
            add(
                "warning",
                "unreachable",
                f"T{g.index + 1} needs {g.dls_required_deg_m:.1f} °/m > BHA "
                f"{math.degrees(g.bha_dls_rad_m):.1f} °/m",
            )
        if frame.fallback:
            add("warning", "fallback", "controller fell back to the directional PID")
        out.extend(shadow_alarms(frame, sc))
    if behind and run_state == "running":
        add(
            "warning",
            "behind",
            f"running at ×{achieved_speed:.0f} of ×{speed:.0f} requested (CPU limit)",
        )
    if build_error:
        add("warning", "build_failed", f"new run not started: {build_error}")
    if run_state == "paused":
        add("info", "paused", "paused")
    if building:
        add("info", "building", f"building a new run ({building})")
    return out
