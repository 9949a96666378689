"""`drilltwin run`: outputs, and bad input → a clear message and exit code 2, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import SCENARIOS


def drilltwin(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "server.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_run_writes_summary_timeseries_and_plots(tmp_path):
    out = tmp_path / "out"
    r = drilltwin("run", str(SCENARIOS / "s1-simple.yaml"), "--out", str(out), "--seed", "3")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["finished"] and s["seed"] == 3
    assert "score" in r.stdout and "FINISHED" in r.stdout
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    for col in ("t_s", "mode", "wob_n", "est_pos_i_x", "truth_pos_i_x", "cmd_td_rpm", "hm_pos_m"):
        assert col in header
    for png in ("path.png", "drilling.png"):
        assert (out / png).stat().st_size > 10_000


def _bad(tmp_path, text: str) -> subprocess.CompletedProcess:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return drilltwin("run", str(p), "--out", str(tmp_path / "o"))


GOOD_TARGETS = "targets: [[0, 0, 0.2], [0.07, 0, 0.5], [0.2, 0.05, 0.8]]\n"


@pytest.mark.parametrize(
    "text, expect",
    [
        ("targets: [[0, 0, 0.2], [0.3, 0.2, 0.5]]\n", "envelope"),
        ("targets: [[0, 0, 0.2], [0.07, 0]]\n", "targets"),
        (GOOD_TARGETS + "controller: {kind: fuzzy}\n", "controller.kind"),
        (GOOD_TARGETS + "bha: {bent_angel_deg: 5}\n", "bha.bent_angel_deg"),
        (GOOD_TARGETS + "dt_s: fast\n", "dt_s"),
        ("targets: [[0, 0, 0.2]\n", "not valid YAML"),
        ("- just\n- a list\n", "mapping"),
        (GOOD_TARGETS + "events: [{action: jam}]\n", "exactly one of"),
    ],
)
def test_bad_scenarios_exit_2_with_a_clear_message(tmp_path, text, expect):
    r = _bad(tmp_path, text)
    assert r.returncode == 2
    assert expect in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_file_exits_2(tmp_path):
    r = drilltwin("run", str(tmp_path / "nope.yaml"))
    assert r.returncode == 2 and "not found" in r.stderr and "Traceback" not in r.stderr
