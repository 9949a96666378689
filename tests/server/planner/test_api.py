"""`server/planner/api.py` and `jobs.py`: the plan job lifecycle over REST — start, progress,
results, a second job refused while one runs, cancel (the partial plan stays), bad and too
large requests (422 naming the field), the files and the scenario of an option."""

from __future__ import annotations

import time

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import scenario_from_dict
from tests.server.conftest import s3_noisy, wait_for
from tests.server.planner.conftest import S3
from tests.server.planner.conftest import SMALL_REQUEST as SMALL


@pytest.fixture(scope="module")
def srv():
    with (
        LiveServer(
            Settings(scenario=s3_noisy(), port=0, viser_port=None, speed=5.0, plan_workers=1)
        ) as s,
        httpx.Client(base_url=s.url, timeout=30.0) as c,
    ):
        yield s, c


def test_bad_and_too_large_requests_name_the_field(srv):
    _, c = srv
    r = c.post("/api/plans", json=SMALL | {"paths": ["zigzag"]})
    assert r.status_code == 422 and "paths" in r.json()["detail"]
    r = c.post("/api/plans", json=SMALL | {"targets": [[0, 0, 0.2], [0.4, 0, 0.5]]})
    assert r.status_code == 422 and "targets" in r.json()["detail"]
    big = {
        "bent_angles": [3, 4, 5.1, 6, 8],
        "paths": ["spline", "circle", "nmpc"],
        "controllers": ["pid", "mpc", "nmpc"],
    }
    r = c.post("/api/plans", json=SMALL | big | {"seeds": 10, "screen_seeds": 10})  # 450 runs
    assert r.status_code == 422 and r.json()["detail"].startswith("seeds:"), r.text
    r = c.post("/api/plans", json=SMALL | {"seeds": 60})
    assert r.status_code == 422 and r.json()["detail"].startswith("seeds:"), r.text
    assert c.get("/api/plans").json()["plans"] == []  # nothing started
    assert c.get("/api/plans/nope").status_code == 404


@pytest.mark.slow
def test_plan_job_lifecycle(srv):
    s, c = srv
    r = c.post("/api/plans", json=SMALL)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    # one job at a time
    r2 = c.post("/api/plans", json=SMALL)
    assert r2.status_code == 409 and jid in r2.json()["detail"]
    # progress, then the results
    seen_rows = wait_for(
        lambda: (c.get(f"/api/plans/{jid}").json().get("plan") or {}).get("ranking"),
        timeout=240,
        what="the first ranked row",
    )
    assert seen_rows[0]["option"]["key"] == "6deg-spline-pid"
    done = wait_for(
        lambda: (j := c.get(f"/api/plans/{jid}").json())["status"] != "running" and j,
        timeout=300,
        what="the plan to finish",
    )
    assert done["status"] == "done", done
    plan = done["plan"]
    assert plan["status"] == "done" and plan["progress"]["done"] == plan["progress"]["total"]
    assert plan["recommended"]["option"]["key"] == "6deg-spline-pid"
    assert len(plan["runs"]) == 2 and plan["floors"][0]["bent_angle_deg"] == 6.0
    png = c.get(f"/api/plans/{jid}/files/distributions.png")
    assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    sc = c.get(f"/api/plans/{jid}/scenario").json()
    got = scenario_from_dict(sc["scenario"])
    assert got.bha.bent_angle_deg == 6.0 and got.targets == S3
    assert c.get(f"/api/plans/{jid}/scenario", params={"option": "9deg-x-y"}).status_code == 422
    # the session kept stepping while the plan ran (the plan ran in other processes)
    assert c.get("/api/health").json()

    # cancel: a larger plan, stopped once it has written a run
    r = c.post("/api/plans", json=SMALL | {"seeds": 6, "screen_seeds": 6})
    assert r.status_code == 202, r.text
    jid2 = r.json()["id"]
    wait_for(
        lambda: (
            ((c.get(f"/api/plans/{jid2}").json().get("plan") or {}).get("progress") or {}).get(
                "done", 0
            )
            >= 1
        ),
        timeout=240,
        what="the second plan to start",
    )
    t0 = time.monotonic()
    r = c.delete(f"/api/plans/{jid2}")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert time.monotonic() - t0 < 20
    part = c.get(f"/api/plans/{jid2}").json()
    assert part["status"] == "cancelled"
    assert part["plan"]["status"] in ("interrupted", "running")
    assert part["plan"]["progress"]["done"] < part["plan"]["progress"]["total"]
    # and a new plan may start again
    r = c.post("/api/plans", json=SMALL)
    assert r.status_code == 202
    c.delete(f"/api/plans/{r.json()['id']}")
    listed = c.get("/api/plans").json()["plans"]
    assert [j["id"] for j in listed][:2] == [jid, jid2]


def test_every_refusal_is_an_error_reply_as_documented(srv):
    """The plan routes refuse in the service's one shape, each status in the OpenAPI document
    with that shape (a 422 from the body's validation and one from the request's rules alike)."""
    import jsonschema

    from server.schema import ErrorReply

    _, c = srv
    spec = c.get("/openapi.json").json()

    def conforms(r: httpx.Response, path: str, method: str) -> None:
        doc = spec["paths"][path][method]["responses"][str(r.status_code)]
        schema = doc["content"]["application/json"]["schema"]
        jsonschema.validate(r.json(), {**schema, "components": spec["components"]})
        ErrorReply.model_validate(r.json())

    for body in ({}, {"scenario": None}, {"targets": S3, "seeds": "2"}, SMALL | {"seeds": 60}):
        r = c.post("/api/plans", json=body)
        assert r.status_code == 422 and r.json()["ok"] is False, (body, r.text)
        conforms(r, "/api/plans", "post")
    # the JSON Schema says so too: exactly one of targets and scenario, neither null
    req = spec["paths"]["/api/plans"]["post"]["requestBody"]["content"]["application/json"]
    for body in ({}, {"scenario": None}, {"targets": S3, "scenario": {}}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(body, {**req["schema"], "components": spec["components"]})
    r = c.post("/api/plans", content=b"{", headers={"content-type": "application/json"})
    assert r.status_code == 400
    conforms(r, "/api/plans", "post")
    r = c.post("/api/plans", content=b"targets=1")
    assert r.status_code == 415
    conforms(r, "/api/plans", "post")
    for path, doc_path, method in (
        ("/api/plans/nope", "/api/plans/{jid}", "get"),
        ("/api/plans/nope", "/api/plans/{jid}", "delete"),
        ("/api/plans/nope/scenario", "/api/plans/{jid}/scenario", "get"),
        ("/api/plans/nope/files/plan.csv", "/api/plans/{jid}/files/{name}", "get"),
    ):
        r = c.request(method.upper(), path)
        assert r.status_code == 404 and "nope" in r.json()["detail"], r.text
        conforms(r, doc_path, method)
