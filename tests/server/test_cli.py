"""`drilltwin run`: outputs, and bad input → a clear message and exit code 2, no traceback."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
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


# ----------------------------------------------------------------------------- user mistakes
def _no_traceback(r: subprocess.CompletedProcess, *words: str) -> None:
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert "running" not in r.stderr  # refused before the run, not after it
    for w in words:
        assert w in r.stderr, r.stderr


def test_negative_seed(tmp_path):
    s1 = str(SCENARIOS / "s1-simple.yaml")
    _no_traceback(drilltwin("run", s1, "--seed", "-1", "--out", str(tmp_path)), "seed")
    _no_traceback(_bad(tmp_path, GOOD_TARGETS + "seed: -1\n"), "seed")


def test_unwritable_out_is_found_before_the_run(tmp_path):
    s1 = str(SCENARIOS / "s1-simple.yaml")
    a_file = tmp_path / "taken"
    a_file.write_text("")
    _no_traceback(drilltwin("run", s1, "--out", str(a_file)), "--out", "not a directory")
    _no_traceback(drilltwin("run", s1, "--out", str(a_file / "sub")), "--out", "cannot create")
    if os.geteuid() == 0:
        ro = Path("/proc")  # root writes anywhere else; nobody can create a file in /proc
    else:
        ro = tmp_path / "read-only"
        ro.mkdir()
        ro.chmod(0o555)
    _no_traceback(drilltwin("run", s1, "--out", str(ro)), "--out", "cannot write")


def test_directory_non_utf8_and_huge_scenarios(tmp_path):
    _no_traceback(drilltwin("run", str(tmp_path)), "is a directory")
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(GOOD_TARGETS.encode() + "name: Süd\n".encode("latin-1"))
    _no_traceback(drilltwin("run", str(latin)), "not UTF-8")
    _no_traceback(
        _bad(tmp_path, GOOD_TARGETS + "description: " + "x" * 20_000 + "\n"), "description"
    )
    big = tmp_path / "big.yaml"
    big.write_text(GOOD_TARGETS + "description: " + "x" * 2_000_000 + "\n")
    _no_traceback(drilltwin("run", str(big)), "too large")


def test_a_thousand_targets_refused_at_once(tmp_path):
    targets = ", ".join(f"[0, 0, {0.11 + 0.0005 * k:.4f}]" for k in range(1000))
    text = f"targets: [{targets}]\nenvelope: {{enforce: false}}\n"
    t0 = time.monotonic()
    _no_traceback(_bad(tmp_path, text), "targets", "20")
    assert time.monotonic() - t0 < 60


def test_envelope_error_names_the_field(tmp_path):
    r = _bad(tmp_path, "targets: [[0, 0, 0.2], [0.3, 0.2, 0.5]]\n")
    _no_traceback(r, "targets: ", "target 2")
    assert "(top level)" not in r.stderr and "targets[1]" not in r.stderr


def test_version():
    r = drilltwin("--version")
    assert r.returncode == 0 and r.stdout.startswith("drilltwin ")
    assert r.stdout.split()[1][0].isdigit() or "unknown" in r.stdout


def _commands(parser: argparse.ArgumentParser, path: str = "drilltwin"):
    """(path, parser) for every command and subcommand, walking the argparse tree."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helped = {a.dest for a in action._choices_actions}
            for name, sub in action.choices.items():
                assert name in helped, f"{path} {name}: no help for the subcommand"
                yield from _commands(sub, f"{path} {name}")


def test_every_option_of_every_command_has_help():
    from server.cli import build_parser

    seen = set()
    for path, parser in _commands(build_parser()):
        seen.add(path)
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            name = "/".join(action.option_strings) or action.dest
            assert action.help and action.help != argparse.SUPPRESS, f"{path} {name}: no help"
    for command in ("run", "serve", "emulate-rig", "replay", "export", "plan"):
        assert f"drilltwin {command}" in seen


def test_bundled_scenario_by_name(tmp_path):
    from server.resources import scenario_path

    assert scenario_path("s3-jam") == SCENARIOS / "s3-jam.yaml"
    assert scenario_path("s3-jam.yaml").resolve() == (SCENARIOS / "s3-jam.yaml").resolve()
    assert scenario_path("no-such-scenario") == Path("no-such-scenario")  # its error names it
    out = tmp_path / "by-name"
    r = drilltwin("run", "s1-simple", "--out", str(out), "--no-plots", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["scenario"] == "s1-simple"
    r = drilltwin("run", "no-such-scenario", cwd=tmp_path)
    assert r.returncode == 2 and "not found" in r.stderr
