"""`drilltwin emulate-rig --control`: a client's set-points drive the emulated rig (a virtual rig
for a team's controller), over OPC UA and JSON, each client in another process than the rig;
`serve --rig URL --control` checks write access at start-up and drives the rig with the twin's
commands.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time

import pytest

from server import resources
from server.riglink.opcua import OpcUaLink
from server.riglink.testing import EmulatorProcess, read_truth_log, serve_rig
from sim_core.config import load_scenario
from sim_core.model import ModelParams
from sim_core.plant import Command
from tests.conftest import ROOT
from tests.server.riglink.test_serve_mirror import _get, wait_until

pytestmark = pytest.mark.slow
SC = load_scenario(resources.bundled_scenarios()[resources.DEFAULT_SCENARIO])
K_HM = ModelParams.from_scenario(SC).k_hm_m_s_per_rpm


def _log(path) -> list[dict]:
    return read_truth_log(path)


def _follows(path, cmd: Command, since_k: int) -> bool:
    """The rig acts on `cmd` (its logged set-point), its top drive has reached the speed and its
    string moves at the commanded hoisting speed (the truth's hoisting-motor position)."""
    recs = [r for r in _log(path) if r["k"] >= since_k]
    acting = [r for r in recs if r["setpoint"] == {"td_rpm": cmd.td_rpm, "hm_rpm": cmd.hm_rpm}]
    if len(acting) < 15:
        return False
    a, b = acting[-11], acting[-1]
    v = (b["truth"]["p_hm_m"] - a["truth"]["p_hm_m"]) / (b["t_s"] - a["t_s"])
    return abs(b["sent"]["td_rpm"] - cmd.td_rpm) < 1e-6 and abs(v - cmd.hm_rpm * K_HM) < 1e-9


def test_opcua_client_drives_the_emulated_rig(tmp_path):
    log = tmp_path / "truth.jsonl"
    with EmulatorProcess("opcua", "--control", truth_log=log) as emu:
        time.sleep(1.0)
        k0 = _log(log)[-1]["k"]
        assert all(r["setpoint"] == {"td_rpm": 0.0, "hm_rpm": 0.0} for r in _log(log))
        link = OpcUaLink(emu.url, control=True, k_wc_n_m=SC.rig.k_wc_n_m, k_hm_m_s_per_rpm=K_HM)
        link.start(wait_s=15)  # control: the set-point nodes must be writable
        try:
            link.reset(wait_s=10)
            for cmd in (Command(30.0, -4.0, True), Command(-12.5, 2.0, True)):
                link.command(cmd)
                t, _ = wait_until(lambda c=cmd: _follows(log, c, k0), 20, every=0.25)
                assert t is not None, f"the rig did not follow {cmd}"
                m = link.latest()
                assert m.sp_td_rpm == pytest.approx(cmd.td_rpm)  # the rig reports it back
        finally:
            link.stop()


async def _ws_commands(url: str, lines: list[str], hold_s: float) -> None:
    from websockets.asyncio.client import connect

    async with connect(url) as ws:
        for line in lines:
            await ws.send(line)
        await asyncio.sleep(hold_s)


def test_json_client_drives_the_emulated_rig(tmp_path):
    log = tmp_path / "truth.jsonl"
    cmd = Command(25.0, -3.0, True)
    with EmulatorProcess("json", "--control", truth_log=log) as emu:
        time.sleep(1.0)
        k0 = _log(log)[-1]["k"]
        client = (
            "import asyncio, sys; from tests.server.riglink.test_emulator_control import "
            "_ws_commands; asyncio.run(_ws_commands(sys.argv[1], sys.argv[2:], 1.0))"
        )
        lines = [
            "not json",
            json.dumps({"td_rpm": 25.0, "hm_rpm": 8.0, "extra": 1}),  # not the schema: ignored
            json.dumps({"td_rpm": cmd.td_rpm, "hm_rpm": cmd.hm_rpm, "motor_on": True}),
        ]
        proc = subprocess.run(
            [sys.executable, "-c", client, emu.url, *lines],
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
            timeout=60,
            capture_output=True,
        )
        assert proc.returncode == 0, proc.stderr.decode()[-500:]
        t, _ = wait_until(lambda: _follows(log, cmd, k0), 20, every=0.25)
        assert t is not None, "the rig did not follow the JSON command"
        assert emu.proc.poll() is None  # the bad lines did not hurt it


def test_serve_control_checks_write_access_and_drives_the_rig(tmp_path):
    with EmulatorProcess("opcua") as emu:  # its set-point nodes are read-only
        proc, _ = serve_rig(emu.url, "--control", stderr=subprocess.PIPE)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 2
        assert b"not writable (control was asked for)" in err
    log = tmp_path / "truth.jsonl"
    with EmulatorProcess("opcua", "--control", truth_log=log) as emu:
        proc, base = serve_rig(emu.url, "--control")
        try:
            _, st = wait_until(lambda: (s := _get(base + "/api/state")) and s["frame"] and s, 90)
            assert st is not None and st["status"]["mirror"]["control"]
            time.sleep(5.0)
            frames = _get(base + "/api/frames?since=-1&limit=1000")["frames"]
        finally:
            proc.terminate()
            proc.wait(10)

    def pair(td: float, hm: float) -> tuple[float, float]:
        return round(td, 6), round(hm, 6)

    commanded = {pair(f["cmd_td_rpm"], f["cmd_hm_rpm"]) for f in frames} - {(0.0, 0.0)}
    acted = {pair(r["setpoint"]["td_rpm"], r["setpoint"]["hm_rpm"]) for r in _log(log)}
    assert commanded and commanded & acted  # the rig acted on the twin's commands
    assert any(f["shadow"]["inputs"] == "setpoints" for f in frames)
