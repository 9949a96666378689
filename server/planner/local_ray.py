"""A private Ray head on this machine (tests, benchmarks, trying `--ray` on a laptop):
`ray start --head --block` on 127.0.0.1 with a given number of CPUs, without token
authentication, stopped together with every process it started.

    with LocalRayHead(cpus=2) as head:
        plan(..., RayExecutor(head.address))

Stopping: SIGTERM to the head (it drains and stops its raylet and GCS), then SIGKILL to whatever
of its processes is left — the `ray::` workers outlive the head when they are busy or idle in
a pool. Its processes are found in /proc: those of the head's own session (the head is started
as a session leader; its children inherit the session) and the head's descendants (walked
before the head is stopped), so no other Ray on the machine is touched. POSIX (Linux /proc)
only: elsewhere the head's process group is killed.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

#: Ray without token authentication (a private cluster of this machine, on the loopback).
RAY_ENV = {"RAY_AUTH_MODE": "disabled", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
PROC = Path("/proc")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stat(pid: int) -> tuple[int, int] | None:
    """(parent pid, session id) of a process, None when it is gone."""
    try:
        text = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) "
    return int(fields[1]), int(fields[3])


def processes_of(head_pid: int) -> set[int]:
    """The head's processes: its session's members and its descendants (pids, itself included
    when alive)."""
    if not PROC.is_dir():
        return set()
    table: dict[int, tuple[int, int]] = {}
    for p in PROC.iterdir():
        if p.name.isdigit() and (st := _stat(int(p.name))) is not None:
            table[int(p.name)] = st
    out = {pid for pid, (_, sid) in table.items() if sid == head_pid}
    frontier = {head_pid} if head_pid in table else set()
    while frontier:
        out |= frontier
        frontier = {pid for pid, (ppid, _) in table.items() if ppid in frontier} - out
    return out


class LocalRayHead:
    """`ray start --head` on 127.0.0.1:`port` (a free one by default) with `cpus` CPUs."""

    def __init__(self, cpus: int = 2, port: int | None = None, env: dict | None = None) -> None:
        self.cpus = cpus
        self.port = port or free_port()
        self.env = os.environ | RAY_ENV | (env or {})
        self.proc: subprocess.Popen | None = None

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def start(self, timeout_s: float = 90.0) -> LocalRayHead:
        """Start the head and wait until its GCS listens (RuntimeError if it does not)."""
        ray_bin = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
        if not Path(ray_bin).exists():
            raise FileNotFoundError("the `ray` command is not on PATH")
        self.proc = subprocess.Popen(
            [ray_bin, "start", "--head", "--node-ip-address", "127.0.0.1",
             "--port", str(self.port), "--num-cpus", str(self.cpus),
             "--include-dashboard=false", "--disable-usage-stats", "--block"],
            env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,
        )  # fmt: skip
        t0 = time.monotonic()
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the Ray head did not start (exit {self.proc.returncode})")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
                    break
            except OSError:
                if time.monotonic() - t0 > timeout_s:
                    self.stop()
                    raise RuntimeError(
                        f"the Ray head did not come up in {timeout_s:.0f} s"
                    ) from None
                time.sleep(0.5)
        time.sleep(2.0)  # the raylet registers after the GCS
        return self

    def stop(self, timeout_s: float = 45.0) -> set[int]:
        """Stop the head, then kill what is left of its processes; returns the pids killed."""
        if self.proc is None:
            return set()
        pid = self.proc.pid
        mine = processes_of(pid)
        self.proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=timeout_s)
        left = (mine | processes_of(pid)) - {os.getpid()}
        killed = set()
        for p in sorted(left):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(p, signal.SIGKILL)
                killed.add(p)
        if not PROC.is_dir():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=5)
        self.proc = None
        return killed

    def __enter__(self) -> LocalRayHead:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
