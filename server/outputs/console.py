"""The one-screen summary `drilltwin run` prints: outcome (and why a run that did not finish
ended), scores, per-target misses, guidance at the targets' depths, surveys, speed and the time
in each state."""

from __future__ import annotations

from pathlib import Path


def _cm(v) -> str:
    """A length in m as `  1.23 cm`; `   n/a   ` (no unit) when there is none."""
    return "   n/a   " if v is None else f"{100.0 * v:6.2f} cm"


def _angle(deg: float | None) -> str:
    """A direction in whole degrees, [0°, 360°): 359.6° reads 0°, not 360°."""
    return "–" if deg is None else f"{round(deg) % 360:d}°"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _guidance_line(g: dict, at_depth: bool = False) -> str:
    """One target's rig-floor numbers (a `TargetGuidance.as_dict()`); `at_depth`: the bit is at
    this target's depth, so only its distance means something."""
    if at_depth:
        return (
            f"target {g['index'] + 1} (at its depth): {100 * g['distance_3d_m']:.2f} cm away, "
            f"{100 * g['distance_across_m']:.2f} cm across the hole"
        )
    inc = g["inclination_to_target_deg"]
    return (
        f"target {g['index'] + 1}: DLS req {g['dls_required_deg_m']:5.1f} of "
        f"{g['bha_dls_deg_m']:.1f} °/m ({'reachable' if g['reachable'] else 'NOT reachable'}), "
        f"dist {100 * g['distance_3d_m']:.2f} cm (across {100 * g['distance_across_m']:.2f}), "
        f"dir az {_angle(g['azimuth_to_target_deg'])} "
        f"inc {'–' if inc is None else f'{inc:.0f}°'}, "
        f"tool face {_angle(g['tool_face_deg'])} ({g['tool_face_mode']})"
    )


def end_reason(s: dict) -> str | None:
    """Why a run that did not finish ended, from its summary: the reason of its transition to
    ABORTED (e.g. the safety sequence or the twist-off limit it gave up on) and the safety
    sequences before it; the time limit; None for a finished or a still-running run."""
    end = s.get("end")
    if end == "aborted" or s.get("final_mode") == "ABORTED":
        trans = s.get("transitions") or []
        last = next((tr for tr in reversed(trans) if tr.get("to") == "ABORTED"), None)
        if last is None:
            return "aborted (no reason recorded)"
        line = f"aborted at t = {float(last['t']):.1f} s in {last['from']}: {last['reason']}"
        safety = [tr for tr in trans if str(tr.get("reason", "")).startswith("safety:")]
        if safety:
            first = safety[0]
            line += (
                f"\n  after {_plural(len(safety), 'safety sequence')}, the first at "
                f"t = {float(first['t']):.1f} s: {first['reason'].removeprefix('safety: ')}"
            )
        return line
    if end == "time limit":
        return (
            f"stopped at the scenario's time limit after {s['sim_time_s']:.1f} s "
            f"(in {s['final_mode']})"
        )
    return None


def print_summary(s: dict, files: list[Path] | None = None) -> None:
    """One screen: outcome (why it ended), scores, per-target misses, time in each state."""
    ok = "FINISHED" if s["finished"] else f"NOT finished ({s['final_mode']})"
    print(f"\n{s['scenario']}  seed {s['seed']}  {ok}")
    why = end_reason(s)
    if why:
        print(f"  {why}")
    print(
        f"  controller {s['controller']} ({s['steering']}), path {s['path_method']}, "
        f"bent angle {s['bent_angle_deg']:.2f}° (DLS {s['bha_dls_deg_m']:.1f} °/m)"
    )
    sa, se = s["score_actual"], s["score_estimated"]
    print(f"  score (sum of misses)  actual {_cm(sa)}   estimated {_cm(se)}")
    print("  target   miss actual   miss estimated   horizontal at TVD")
    hm = s.get("horizontal_miss_at_tvd_actual") or [None] * len(s["target_errors_estimated"])
    ea = s["target_errors_actual"] or [None] * len(s["target_errors_estimated"])
    for i, (a, e, h) in enumerate(zip(ea, s["target_errors_estimated"], hm, strict=False)):
        print(f"  {i + 1:>6}   {_cm(a)}      {_cm(e)}        {_cm(h)}")
    g = s.get("guidance_at_targets")
    if g:
        print("  guidance when the bit reached each target's depth (from the estimate):")
        for entry in g:
            print(f"    at target {entry['target'] + 1} (MD {entry['md_m']:.3f} m):")
            for row in entry["estimate"]:
                print("      " + _guidance_line(row, at_depth=row["index"] == entry["target"]))
    sv = s.get("survey") or {}
    if sv.get("taken"):
        err = sv.get("bit_error_actual_m")
        print(
            f"  surveys: {_plural(sv['stations'], 'station')} every {100 * sv['interval_m']:.1f} cm "
            f"({sv['failed_qc']} failed QC, {sv['retakes']} re-measured)"
            + ("" if err is None else f"; projection to the bit {_cm(err).strip()} from truth")
        )
    rtf = s.get("realtime_factor")
    print(
        f"  simulated {s['sim_time_s']:.1f} s in {s['wall_time_s']:.2f} s"
        + (f" ({rtf:.0f}× real time)" if rtf else "")
        + f"; safety sequences {s['safety_sequences']}, solver fallbacks {s['fallbacks']}"
    )
    dur = s["state_durations"]
    print("  time per state: " + ", ".join(f"{k} {v:.0f} s" for k, v in dur.items() if v > 0))
    if s.get("path_warnings"):
        for w in s["path_warnings"]:
            print(f"  path warning: {w}")
    if files:
        print(f"  wrote {len(files)} files to {files[0].parent}/")
