"""The one-screen summary of `drilltwin run`: units only where there is a number, directions in
[0°, 360°), plurals right, targets numbered from 1, no steering numbers for a reached target."""

from __future__ import annotations

import re

from server.outputs.console import _angle, _cm, _plural, print_summary
from tests.conftest import surveyed_run


def test_helpers():
    assert _cm(None).strip() == "n/a" and "cm" not in _cm(None)
    assert _cm(0.0123).strip() == "1.23 cm"
    assert _angle(359.6) == "0°" and _angle(0.4) == "0°" and _angle(180.2) == "180°"
    assert _angle(None) == "–"
    assert _plural(1, "station") == "1 station" and _plural(2, "station") == "2 stations"


def test_summary_of_a_surveyed_run(capsys):
    r = surveyed_run()
    s = dict(r.summary)
    s["horizontal_miss_at_tvd_actual"] = [None] * len(s["target_errors_estimated"])
    print_summary(s)
    out = capsys.readouterr().out
    assert "n/a cm" not in out and "n/a" in out
    assert " 360°" not in out
    assert re.search(r"surveys: \d+ stations? every", out) and "1 stations" not in out
    n = len(s["targets"])
    assert f"at target {n} " in out and "at target 0 " not in out and "target 0:" not in out
    # the target the bit is at: its distance only, never a DLS of thousands of °/m
    for line in out.splitlines():
        m = re.search(r"DLS req\s+([\d.]+)", line)
        if m:
            assert float(m.group(1)) < 1000.0, line


def test_one_station_reads_singular(capsys):
    s = dict(surveyed_run().summary)
    s["survey"] = {**s["survey"], "stations": 1}
    print_summary(s)
    assert "surveys: 1 station every" in capsys.readouterr().out


def test_an_aborted_run_says_why(capsys):
    """s3-twist-off gives up after its safety sequences on the twist-off limit: the summary
    says so, with the reason of the abort and of the first safety sequence."""
    from tests.conftest import run_scenario

    s = run_scenario("s3-twist-off").summary
    assert s["end"] == "aborted"
    print_summary(s)
    out = capsys.readouterr().out
    abort = next(tr for tr in s["transitions"] if tr["to"] == "ABORTED")
    assert "aborted at t = " in out and abort["reason"] in out
    assert "twist-off limit" in out
    assert re.search(r"after \d+ safety sequences?, the first at t = [\d.]+ s: TD torque", out)


def test_a_time_limit_and_a_finished_run(capsys):
    s = dict(surveyed_run().summary)
    print_summary(s)
    out = capsys.readouterr().out
    assert "FINISHED" in out and "aborted" not in out and "time limit" not in out
    s.update(end="time limit", finished=False, final_mode="DIRECTIONAL_DRILLING")
    print_summary(s)
    out = capsys.readouterr().out
    assert "stopped at the scenario's time limit after" in out and "DIRECTIONAL_DRILLING" in out


def test_an_abort_without_a_recorded_reason(capsys):
    s = dict(surveyed_run().summary)
    s.update(end="aborted", finished=False, final_mode="ABORTED", transitions=[])
    print_summary(s)
    assert "aborted (no reason recorded)" in capsys.readouterr().out
