"""Schemathesis against a live `drilltwin serve` (a real subprocess on free ports): generated
requests, valid and invalid, for every operation of the OpenAPI document, with every check of
schemathesis — 0 server errors, 0 schema violations.

Bounded: at least 1,000 requests in at most 3 minutes. Checks left out, each with its reason
(see also tests/server/schemathesis.toml):

- the live feed (GET /api/feed) is not fuzzed: an endless event stream (tests/server/test_api.py
  tests it);
- positive-data acceptance is off for /api/actions/targets, /scenario and /bent-angle: bodies
  that pass the JSON Schema are then checked against rules a JSON Schema cannot state (targets
  in order of depth and inside the competition envelope, a bent angle from the scenario's BHA
  set, a scenario's cross-field rules) and refused with 422 naming the rule, by design;
- the response-time check is off: building a new twin takes seconds on a loaded machine; speed
  is measured by the benchmarks.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFIG = Path(__file__).with_name("schemathesis.toml")
MIN_REQUESTS = 1000
MAX_SECONDS = 180.0
DOMAIN_RULES = "^/api/actions/(targets|scenario|bent-angle)$"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def service():
    port, vport = _free_port(), _free_port()
    cmd = [sys.executable, "-m", "server.cli", "serve", "--port", str(port)]
    cmd += ["--viser-port", str(vport), "--speed", "50", "--loop"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("DRILLTWIN_TOKEN", None)  # loopback without a token: actions are open
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    url = f"http://127.0.0.1:{port}"
    try:
        t0 = time.monotonic()
        while True:
            try:
                if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert proc.poll() is None and time.monotonic() - t0 < 90, "the service did not start"
            time.sleep(0.3)
        yield url, proc
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


CHECKS = [  # every check of schemathesis 4.32 except the response-time limit (see above)
    "not_a_server_error",
    "status_code_conformance",
    "content_type_conformance",
    "response_headers_conformance",
    "response_schema_conformance",
    "negative_data_rejection",
    "positive_data_acceptance",
    "missing_required_header",
    "unsupported_method",
    "allow_header_conformance",
    "use_after_free",
    "ensure_resource_availability",
    "ignored_auth",
    "object_level_authorization",
]


def _st(url: str, out: Path, budget_s: float, *extra: str, checks=tuple(CHECKS)) -> dict:
    """One `st run`; returns its JSON report and the HAR of every request it sent."""
    out.mkdir(parents=True, exist_ok=True)
    cmd = [shutil.which("st") or "st", "--config-file", str(CONFIG), "run"]
    cmd += [url + "/openapi.json", "--checks", ",".join(checks)]
    cmd += ["--seed", "1", "--no-color", "--report", "json,har", "--report-dir", str(out), *extra]
    got = subprocess.run(cmd, capture_output=True, text=True, timeout=budget_s + 60)
    report = json.loads(next(out.glob("json-*.json")).read_text())
    har = json.loads(next(out.glob("har-*.json")).read_text())
    return {"rc": got.returncode, "out": got.stdout[-6000:], "report": report, "har": har}


@pytest.mark.slow
def test_fuzz_the_live_service(service, tmp_path):
    if shutil.which("st") is None:
        pytest.skip("schemathesis (its `st` command) is not installed")
    url, proc = service
    t0 = time.monotonic()
    runs = [
        _st(url, tmp_path / "all", MAX_SECONDS, "--exclude-path-regex", DOMAIN_RULES),
        _st(
            url,
            tmp_path / "domain",
            MAX_SECONDS,
            "--include-path-regex",
            DOMAIN_RULES,
            checks=tuple(c for c in CHECKS if c != "positive_data_acceptance"),
        ),
    ]
    took = time.monotonic() - t0
    entries = [e for r in runs for e in r["har"]["log"]["entries"]]
    statuses = [e["response"]["status"] for e in entries]
    for r in runs:
        assert r["rc"] == 0 and not r["report"]["failures"], r["out"]
    assert all(s < 500 for s in statuses), sorted(set(statuses))
    assert len(entries) >= MIN_REQUESTS, len(entries)
    assert took <= MAX_SECONDS, took
    h = httpx.get(url + "/api/health", timeout=10).json()
    assert h["thread_alive"] and h["status"] == "ok"
    print(
        f"schemathesis: {len(entries)} requests in {took:.0f} s, statuses {sorted(set(statuses))}"
    )
