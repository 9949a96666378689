"""One request cannot take the service down or swamp it: non-physical scenarios, deep nesting,
huge counts and huge bodies are refused with a 4xx naming the field; the session keeps stepping."""

from __future__ import annotations

import httpx

from server.limits import MAX_BODY_BYTES
from tests.server.conftest import wait_for

JSON = {"content-type": "application/json"}


def stepping(c: httpx.Client) -> None:
    t0 = c.get("/api/state").json()["t_s"]
    wait_for(lambda: c.get("/api/state").json()["t_s"] > t0, timeout=10, what="stepping")
    h = c.get("/api/health").json()
    assert h["thread_alive"] and h["status"] == "ok", h


def test_non_physical_bha_refused(fresh):
    _, c = fresh(speed=50.0)
    yaml = "name: x\ntargets: [[0,0,0.2],[0.07,0,0.5]]\nbha: {l1_m: 5.0e-324, l2_m: 5.0e-324}\n"
    r = c.post("/api/actions/scenario", json={"yaml": yaml})
    assert r.status_code == 422 and "bha.l1_m" in r.json()["detail"]
    r = c.post("/api/actions/scenario", json={"scenario": {"targets": [[0, 0, 0.2]], "seed": -1}})
    assert r.status_code == 422 and "seed" in r.json()["detail"]
    stepping(c)


def test_deep_yaml_and_json_refused(fresh):
    _, c = fresh(speed=50.0)
    r = c.post("/api/actions/scenario", json={"yaml": "[" * 2000 + "]" * 2000})
    assert r.status_code == 422 and "nested too deeply" in r.json()["detail"]
    body = '{"scenario": {"targets": ' + "[" * 50_000 + "]" * 50_000 + "}}"
    r = c.post("/api/actions/scenario", content=body.encode(), headers=JSON)
    assert 400 <= r.status_code < 500, r.text
    stepping(c)


def test_counts_and_sizes_refused(fresh):
    _, c = fresh(speed=50.0)
    many = [[0.0, 0.0, 0.11 + 0.0001 * k] for k in range(10_000)]
    r = c.post("/api/actions/targets", json={"targets": many})
    assert r.status_code == 422 and "targets" in r.json()["detail"]
    r = c.post("/api/actions/reset", json={"seed": -1})
    assert r.status_code == 422 and "seed" in r.json()["detail"]
    name = "n" * 5_000_000
    r = c.post("/api/actions/scenario", json={"scenario": {"targets": [[0, 0, 0.3]], "name": name}})
    assert r.status_code == 413 and "body" in r.json()["detail"]
    r = c.post(
        "/api/actions/scenario", json={"scenario": {"targets": [[0, 0, 0.3]], "name": "n" * 300}}
    )
    assert r.status_code == 422 and "name" in r.json()["detail"]
    assert len(c.get("/api/state").content) < 200_000  # the feed's message stays small
    stepping(c)


def test_body_limit_with_and_without_content_length(fresh):
    _, c = fresh(speed=50.0)
    big = b'{"yaml": "' + b"x" * (MAX_BODY_BYTES + 10) + b'"}'
    r = c.post("/api/actions/scenario", content=big, headers=JSON)
    assert r.status_code == 413

    def chunks():
        for _ in range(20):
            yield b"x" * (MAX_BODY_BYTES // 10)

    r = c.post("/api/actions/scenario", content=chunks(), headers=JSON)  # chunked, no length
    assert r.status_code == 413
    stepping(c)
