"""`server/planner/local_ray.py`: a private Ray head's processes are found through /proc (its
session and its descendants, nothing else), and stopping the head leaves none of them running —
the `ray::` workers included."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from server.planner.local_ray import RAY_ENV, LocalRayHead, processes_of
from tests.server.planner.conftest import ROOT


def test_processes_of_finds_a_session_and_its_descendants_only():
    # a session leader with a child and a grandchild (sleep), started like the head
    code = "import subprocess, time; subprocess.Popen(['sleep', '30']); time.sleep(30)"
    leader = subprocess.Popen(
        ["sh", "-c", f'{sys.executable} -c "{code}" & sleep 30'], start_new_session=True
    )
    try:
        time.sleep(1.0)
        found = processes_of(leader.pid)
        assert leader.pid in found and len(found) >= 4  # sh, python, two sleeps
        assert os.getpid() not in found
        head = LocalRayHead()
        head.proc = leader  # stop() as for a head: SIGTERM, then SIGKILL what is left
        head.stop(timeout_s=2.0)
        time.sleep(0.2)
        assert not [p for p in found if os.path.exists(f"/proc/{p}") and _alive(p)]
    finally:
        if leader.poll() is None:
            leader.kill()


def _worker_pid() -> int:
    return os.getpid()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie is dead
    except OSError:
        return False


@pytest.mark.slow
def test_stopping_the_head_leaves_no_ray_worker(monkeypatch):
    for k, v in RAY_ENV.items():  # before Ray reads them
        monkeypatch.setenv(k, v)
    ray = pytest.importorskip("ray", reason='needs Ray: pip install "drilltwin[cluster]"')
    head = LocalRayHead(cpus=1, env={"PYTHONPATH": str(ROOT)}).start()
    try:
        ray.init(address=head.address, log_to_driver=False, logging_level="ERROR")
        try:
            worker_pid = ray.get(ray.remote(_worker_pid).remote(), timeout=120)
            mine = processes_of(head.proc.pid)
            assert worker_pid in mine  # the ray:: worker is one of the head's processes
        finally:
            ray.shutdown()
    finally:
        head.stop()
    time.sleep(0.5)
    left = [p for p in mine if _alive(p)]
    assert not left, [Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ") for p in left]
