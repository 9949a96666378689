"""Run `drilltwin emulate-rig` in a child process on a free port (tests, benchmarks, classrooms).

    with EmulatorProcess("wits0", "--speed", "2") as emu:
        link = Wits0Link(emu.url, ...)

`kill()` ends it the hard way (SIGKILL), `restart()` (or `start()` again) starts it again on the
same port with the same rig clock (`--clock-origin` of the first start: a restarted rig's clock
goes on, it does not jump back to the wall clock when the emulator runs faster than real time);
leaving the block always stops it.
"""

from __future__ import annotations

import json
import os
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from server.testing import stop_process


def read_truth_log(path: str | Path) -> list[dict]:
    """The records of an emulator's `--truth-log` (JSON lines), complete lines only.

    The emulator appends while it runs: a line still being written (no newline yet) is left
    for the next read instead of failing to parse."""
    text = Path(path).read_text() if Path(path).exists() else ""
    complete = text[: text.rfind("\n") + 1]
    return [json.loads(line) for line in complete.splitlines() if line.strip()]


def free_port() -> int:
    """A TCP port that was free a moment ago on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve_rig(rig_url: str, *extra: str, stderr=subprocess.DEVNULL) -> tuple[subprocess.Popen, str]:
    """`drilltwin serve --rig rig_url [extra…]` in a child process on a free port, its 3-D
    view on a port the system picks; (the process, its base URL). The caller stops it
    (`server.testing.stop_process`)."""
    port = free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--rig", rig_url, "--port", str(port)]
    cmd += ["--viser-port", "0", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=stderr, env=dict(os.environ))
    return proc, f"http://127.0.0.1:{port}"


class EmulatorProcess:
    def __init__(
        self,
        protocol: str,
        *args: str,
        port: int | None = None,
        truth_log: str | Path | None = None,
        startup_s: float = 60.0,
    ):
        self.protocol = protocol
        self.args = list(args)
        self.port = port or free_port()
        self.truth_log = Path(truth_log) if truth_log else None
        self.startup_s = startup_s
        self.proc: subprocess.Popen | None = None
        self.url = ""
        self.clock_origin: float | None = None  # UNIX s, set at the first start

    def start(self) -> EmulatorProcess:
        cmd = [
            sys.executable,
            "-m",
            "server.cli",
            "emulate-rig",
            "--protocol",
            self.protocol,
            "--port",
            str(self.port),
            *self.args,
        ]
        if self.truth_log is not None:
            cmd += ["--truth-log", str(self.truth_log)]
        if self.clock_origin is None:
            self.clock_origin = time.time()
        cmd += ["--clock-origin", repr(self.clock_origin)]
        self.proc = subprocess.Popen(
            cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=dict(os.environ)
        )
        end = time.monotonic() + self.startup_s
        buf = b""
        while b"serving " not in buf:
            left = end - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                err = buf.decode(errors="replace")
                code = self.proc.poll()
                self.stop()
                why = (
                    f"exited with code {code}"
                    if code is not None
                    else f"silent for {self.startup_s:g} s"
                )
                raise RuntimeError(f"emulate-rig did not start ({why}): {err.strip()[-500:]}")
            ready, _, _ = select.select([self.proc.stderr], [], [], min(left, 0.2))
            if ready:
                chunk = os.read(self.proc.stderr.fileno(), 4096)
                buf += chunk
        line = next(x for x in buf.decode().splitlines() if "serving " in x)
        self.url = line.split("serving ", 1)[1].strip()
        self.log = buf
        threading.Thread(target=self._drain, args=(self.proc,), daemon=True).start()
        return self

    def _drain(self, proc: subprocess.Popen) -> None:
        """Keep reading the child's stderr so it never blocks on a full pipe."""
        try:
            while chunk := os.read(proc.stderr.fileno(), 4096):
                self.log += chunk
        except (OSError, ValueError):
            pass

    def kill(self) -> None:
        """SIGKILL, as a crash or a pulled cable would end it."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def restart(self) -> EmulatorProcess:
        self.kill()
        return self.start()

    def stop(self) -> None:
        if self.proc is None:
            return
        stop_process(self.proc, 10)
        if self.proc.stderr is not None:
            self.proc.stderr.close()
        self.proc = None

    def __enter__(self) -> EmulatorProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
