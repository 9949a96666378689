"""Schemathesis against a live `drilltwin serve` (a real subprocess on free ports, with a control
token it is given): generated requests, valid and invalid, for every operation of the OpenAPI
document, with every check of schemathesis — 0 server errors, 0 schema violations.

Bounded: at least 1,000 requests, each `st` process stopped after 3 minutes. The operations are
split into four groups that run side by side (separate `st` processes, one worker each: schemathesis's
worker threads hit a CPython 3.11 `ast` race in hypothesis, "AST constructor recursion depth
mismatch"), so the operations that build a new twin (seconds each) do not hold up the rest.

Left out, each with its reason (tests/server/schemathesis.toml):

- positive-data acceptance for POST /api/actions/targets, /scenario, /bent-angle and /api/plans:
  bodies that pass the JSON Schema are then checked against rules a JSON Schema cannot state
  (targets in order of depth and inside the competition envelope, a bent angle from the
  scenario's BHA set, a scenario's cross-field rules) and refused with 422 naming the rule;
- the response-time limit (not given): building a new twin takes seconds on a loaded machine;
  speed is measured by the benchmarks.
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import httpx
import pytest

from server.testing import stop_process

ROOT = Path(__file__).resolve().parents[2]
CONFIG = Path(__file__).with_name("schemathesis.toml")
MIN_REQUESTS = 1000
MAX_SECONDS = 180.0
# side-by-side groups (one `st` process each): the operations that build a new twin in two
# groups of their own, the other actions with the plans, and the reads (every operation in none
# of those). More groups do not help on two cores: each `st` process spends seconds starting.
GROUP_PATHS = {
    "rebuilds-a": "^/api/(actions/(reset|targets)|deliverables/report.html)$",
    "rebuilds-b": "^/api/actions/(controller|path-method|scenario)$",
    "actions": "^/api/(actions/(start|pause|resume|speed|jam|bent-angle)|plans|scene/candidates)$",
}
IN_A_GROUP = "|".join(f"({rx})" for rx in GROUP_PATHS.values())
GROUPS = {n: ["--include-path-regex", rx] for n, rx in GROUP_PATHS.items()}
GROUPS["reads"] = ["--exclude-path-regex", IN_A_GROUP]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_healthy(url: str, proc: subprocess.Popen, timeout_s: float = 90.0) -> None:
    t0 = time.monotonic()
    while True:
        try:
            if httpx.get(url + "/api/health", timeout=2.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        assert proc.poll() is None, "the service exited at start-up"
        assert time.monotonic() - t0 < timeout_s, "the service did not start"
        time.sleep(0.3)


@pytest.fixture
def service(tmp_path):
    """`drilltwin serve` (3-D view included) with a control token; yields (url, token)."""
    token = secrets.token_urlsafe(18)
    port, vport = _free_port(), _free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--port", str(port)]
    cmd += ["--viser-port", str(vport), "--speed", "50", "--loop"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "DRILLTWIN_TOKEN": token}
    log = (tmp_path / "serve.log").open("w")
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_healthy(url, proc)
        yield url, token
    finally:
        stop_process(proc, 15)
        log.close()


def _st_command(url: str, token: str, out: Path, group: list[str]) -> list[str]:
    # schemathesis's `st` command, run by this interpreter (a venv's bin/ need not be on PATH)
    cmd = [sys.executable, "-m", "schemathesis.cli", "--config-file", str(CONFIG), "run"]
    cmd += [url + "/openapi.json", "-H", f"Authorization: Bearer {token}", "--workers", "1"]
    cmd += ["--seed", "1", "--no-color", "--output-truncate", "true"]
    return cmd + ["--report", "json,har", "--report-dir", str(out), *group]


def _run_groups(url: str, token: str, root: Path) -> tuple[dict, float]:
    """Every group's `st run` side by side; each stopped after MAX_SECONDS. Returns, per group,
    its exit code, output tail, JSON report and HAR entries, and the wall time of them all."""
    procs = {}
    t0 = time.monotonic()
    for name, group in GROUPS.items():
        out = root / name
        out.mkdir(parents=True)
        log = (out / "st.log").open("w")
        cmd = _st_command(url, token, out, group)
        # cwd: schemathesis keeps its cache (.schemathesis/) there, not in the source tree
        proc = subprocess.Popen(cmd, cwd=out, stdout=log, stderr=subprocess.STDOUT)
        procs[name] = (proc, log, out)
    runs = {}
    for name, (proc, log, out) in procs.items():
        left = max(1.0, MAX_SECONDS - (time.monotonic() - t0))
        try:
            rc = proc.wait(left)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
            rc = None  # over the bound
        log.close()
        text = (out / "st.log").read_text(errors="replace")
        reports = sorted(out.glob("json-*.json"))
        hars = sorted(out.glob("har-*.json"))
        runs[name] = {
            "rc": rc,
            "out": text[-6000:],
            "report": json.loads(reports[0].read_text()) if reports else None,
            "entries": json.loads(hars[0].read_text())["log"]["entries"] if hars else [],
        }
    return runs, time.monotonic() - t0


@pytest.mark.slow
def test_fuzz_the_live_service(service, tmp_path):
    pytest.importorskip("schemathesis", reason="schemathesis (the test extra) is not installed")
    url, token = service
    runs, took = _run_groups(url, token, tmp_path / "st")
    entries = [e for r in runs.values() for e in r["entries"]]
    statuses = Counter(e["response"]["status"] for e in entries)
    per_group = ", ".join(f"{n}: {len(r['entries'])}" for n, r in runs.items())
    print(
        f"schemathesis: {len(entries)} requests in {took:.0f} s ({per_group}); "
        f"statuses {dict(sorted(statuses.items()))}"
    )
    for name, r in runs.items():
        assert r["rc"] is not None, f"{name}: stopped after {MAX_SECONDS:.0f} s\n{r['out']}"
        rep = r["report"]
        assert rep is not None and rep["complete"], f"{name}: no complete report\n{r['out']}"
        assert not rep["failures"] and not rep["errors"], f"{name}:\n{r['out']}"
        assert r["rc"] == 0, f"{name}:\n{r['out']}"
    assert not [s for s in statuses if s >= 500], statuses
    assert len(entries) >= MIN_REQUESTS, len(entries)
    # the token let actions through (and requests without it were refused): actions exercised
    accepted = Counter(
        e["request"]["url"].split("/api/actions/")[1].split("?")[0]
        for e in entries
        if "/api/actions/" in e["request"]["url"] and e["response"]["status"] == 200
    )
    assert {"reset", "speed", "controller", "path-method"} <= set(accepted), accepted
    assert statuses[401] > 0, "no request without the token was sent"
    h = httpx.get(url + "/api/health", timeout=10).json()
    assert h["thread_alive"] and h["status"] == "ok", h
