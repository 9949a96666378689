"""`drilltwin plan` (server/planner/cli.py): bad input → one message naming the flag, exit 2;
Ctrl-C → the workers stop, a valid partial plan.json, exit 130."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from server.planner import cli
from tests.server.planner.conftest import ROOT, SCENARIOS

S3 = "[[0,0,0.2],[0.07,0,0.5],[0.2,0.05,0.8]]"


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="drilltwin")
    cli.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["plan", *argv])


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--targets", "[[0,0,0.2],[0.3,0,0.5]]"], "--targets"),  # outside the envelope
        (["--targets", "[[0,0,0.2],[0.3,0"], "--targets: not a JSON list"),
        (["--targets", S3, "--paths", "spline,zigzag"], "--paths"),
        (["--targets", S3, "--controllers", "lqr"], "--controllers"),
        (["--targets", S3, "--bent-angles", "5.1,x"], "--bent-angles"),
        (["--targets", S3, "--bent-angles", "5.1,20"], "--bent-angles"),
        (["--targets", S3, "--seeds", "0"], "--seeds"),
        (["--targets", S3, "--noise", "loud"], "--noise"),
        (["--targets", S3, "--tolerance", "0.01,0.02"], "--tolerance"),
        (["--targets", S3, "--workers", "0"], "--workers"),
        (["--scenario", "no/such/file.yaml"], "--scenario: scenario file not found"),
    ],
)
def test_bad_input_names_the_flag_and_exits_2(argv, says, capsys, tmp_path):
    code = cli.main(_args(*argv, "--out", str(tmp_path)))
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("drilltwin: error: ")
    assert says in err, err
    assert "Traceback" not in err


def test_an_unreachable_cluster_is_a_usage_error(capsys, tmp_path):
    pytest.importorskip("ray")
    code = cli.main(_args("--targets", S3, "--ray", "127.0.0.1:9", "--out", str(tmp_path)))
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("drilltwin: error: --ray: cannot connect"), err


@pytest.mark.slow
def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_leaves_a_valid_partial_plan(tmp_path):
    out = tmp_path / "plan"
    cmd = [sys.executable, "-m", "server.cli", "plan", "--scenario",
           str(SCENARIOS / "s3-competition-noisy.yaml"), "--bent-angles", "5.1,6",
           "--paths", "spline", "--controllers", "pid", "--seeds", "6", "--screen-seeds", "3",
           "--workers", "1", "--quiet", "--out", str(out)]  # fmt: skip
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    # a process started in the background by a shell inherits SIGINT ignored, and Python then
    # never turns it into KeyboardInterrupt: the planner gets the disposition Ctrl-C has
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint_default)  # fmt: skip
    try:
        t0 = time.monotonic()
        # wait until a closed-loop run has finished (the cache holds the floors and the runs)
        while len(list((out / "cache").glob("*/*.json"))) < 3:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < 150, "no run finished in 150 s"
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    doc = json.loads((out / "plan.json").read_text())
    assert doc["status"] == "interrupted" and doc["recommended"] is None
    assert 3 <= doc["progress"]["done"] < doc["progress"]["total"]
    assert len(doc["floors"]) == 2 and doc["runs"]
    assert all(r["finished"] for r in doc["runs"])
    assert doc["ranking"] and all(r["stage"] == "screen" for r in doc["ranking"])
    assert (out / "plan.csv").exists()
