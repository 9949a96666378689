"""`drilltwin emulate-rig`: bad input gets one message naming the option and exit code 2."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "server.cli", "emulate-rig", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--protocol", "wits0", "--fault", "bogus"], "--fault"),
        (["--protocol", "modbus"], "--protocol"),
        (["--protocol", "wits0", "--scenario", "no/such.yaml"], "no/such.yaml"),
        (["--protocol", "wits0", "--speed", "0"], "--speed"),
        (["--protocol", "wits0", "--fault-every", "1", "--fault", "nan"], "--fault-every"),
        (["--protocol", "opcua", "--udp", "127.0.0.1:9"], "--udp"),
    ],
)
def test_bad_input_exit_2(args, needle):
    r = _run(*args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr


def test_port_in_use_is_a_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = _run("--protocol", "wits0", "--port", str(port))
    assert r.returncode == 2 and "already in use" in r.stderr and "Traceback" not in r.stderr
