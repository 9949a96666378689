"""The REST answers agree with the OpenAPI document: every refusal is the documented JSON shape,
400 and 422 are documented, OPTIONS and 405 carry `Allow`, request bodies are strictly typed and
the JSON Schema states every bound the validation applies."""

from __future__ import annotations

import json

import jsonschema
import pytest

from server.access import AccessPolicy
from server.limits import MAX_BODY_BYTES, MAX_YAML_CHARS
from server.schema import ErrorReply
from tests.server.conftest import wait_for

JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def api(live, client):
    return client, client.get("/openapi.json").json()


def _error_schema(spec: dict, path: str, method: str, code: int) -> dict:
    resp = spec["paths"][path][method]["responses"][str(code)]
    return {**resp["content"]["application/json"]["schema"], "components": spec["components"]}


def _conforms(body: dict, schema: dict) -> None:
    jsonschema.validate(body, schema)  # refs resolve against the components carried along


def test_422_and_400_are_documented_and_match(api):
    c, spec = api
    r = c.post("/api/actions/speed", json={"speed": True})
    assert r.status_code == 422
    body = r.json()
    assert isinstance(body["detail"], str) and "speed" in body["detail"]
    assert body["errors"][0]["loc"] == ["body", "speed"]
    _conforms(body, _error_schema(spec, "/api/actions/speed", "post", 422))
    r = c.post("/api/actions/speed", content=b'{"speed": ', headers=JSON)
    assert r.status_code == 400
    _conforms(r.json(), _error_schema(spec, "/api/actions/speed", "post", 400))
    ErrorReply.model_validate(r.json())


def test_refused_action_matches_the_schema(api):
    c, spec = api
    r = c.post("/api/actions/resume", json={})  # the run is not paused
    assert r.status_code == 409
    _conforms(r.json(), _error_schema(spec, "/api/actions/resume", "post", 409))


@pytest.mark.parametrize(
    ("path", "body", "field"),
    [
        ("speed", {"speed": True}, "speed"),
        ("speed", {"speed": "50"}, "speed"),
        ("reset", {"seed": None, "start": 0}, "start"),
        ("reset", {"seed": -1}, "seed"),
        ("reset", {"seed": 1.5}, "seed"),
        ("controller", {"kind": ""}, "kind"),
        ("path-method", {"method": ""}, "method"),
        ("targets", {"targets": [[0]]}, "targets"),
        ("targets", {"targets": [[0, 0, "0.3"]]}, "targets"),
        ("bent-angle", {"bent_angle_deg": 90}, "bent_angle_deg"),
    ],
)
def test_strict_bodies(api, path, body, field):
    c, spec = api
    r = c.post(f"/api/actions/{path}", json=body)
    assert r.status_code == 422, (body, r.text)
    assert field in r.json()["detail"]
    # and the JSON Schema of the body says so too: validation and schema agree
    schema = spec["paths"][f"/api/actions/{path}"]["post"]["requestBody"]["content"][
        "application/json"
    ]["schema"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(body, {**schema, "components": spec["components"]})


def test_options_and_405_carry_allow(api):
    c, _ = api
    r = c.options("/api/state")
    assert r.status_code == 204 and "GET" in r.headers["allow"]
    r = c.options("/api/actions/jam")
    assert r.status_code == 204 and "POST" in r.headers["allow"]
    r = c.put("/api/state", json={})
    assert r.status_code == 405 and "GET" in r.headers["allow"]
    assert r.json()["ok"] is False and "PUT" in r.json()["detail"]
    r = c.get("/api/actions/jam")
    assert r.status_code == 405 and r.headers["allow"] == "OPTIONS, POST"
    r = c.get("/api/no-such-thing")
    assert r.status_code == 404 and "no endpoint" in r.json()["detail"]
    assert c.options("/api/no-such-thing").status_code == 404


def test_head_answers_as_get_without_the_body(api):
    c, _ = api
    for path in ("/api/schema", "/api/scenario", "/api/health", "/api/frames?limit=2"):
        got, head = c.get(path), c.head(path)
        assert head.status_code == got.status_code == 200, (path, head.status_code)
        assert head.content == b""
        assert head.headers["content-type"] == got.headers["content-type"]
    assert int(c.head("/api/schema").headers["content-length"]) == len(c.get("/api/schema").content)
    # a refusal too: HEAD of a bad query answers GET's 422
    assert c.head("/api/frames?limit=0").status_code == c.get("/api/frames?limit=0").status_code
    # HEAD of a path that takes no GET: 405 with Allow
    r = c.head("/api/actions/jam")
    assert r.status_code == 405 and r.headers["allow"] == "OPTIONS, POST"
    assert "HEAD" in c.options("/api/state").headers["allow"].split(", ")


def test_head_of_the_live_feed_returns_at_once(api, live):
    c, _ = api
    for _ in range(3):
        r = c.head("/api/feed", timeout=5.0)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        assert r.content == b""
    # no stream is left open behind a HEAD
    wait_for(lambda: c.get("/api/health").json()["subscribers"] == 0, what="no feed subscriber")


def test_unrouted_requests_get_404_or_405_not_a_guard_refusal(fresh):
    """POST (or PUT, DELETE) where no endpoint takes it changes nothing: 405 with `Allow` (or
    404 for no endpoint), whatever the body, the token or the origin."""
    _, c = fresh(access=AccessPolicy("token-for-routing-tests"))
    for method, path in (("POST", "/api/state"), ("DELETE", "/api/health"), ("PUT", "/api/plans")):
        r = c.request(method, path, content=b"x", headers={"content-type": "text/plain"})
        assert r.status_code == 405, (method, path, r.status_code, r.text)
        assert "GET" in r.headers["allow"] and method not in r.headers["allow"]
        ErrorReply.model_validate(r.json())
    r = c.post("/api/no-such-action", json={}, headers={"origin": "http://evil.example"})
    assert r.status_code == 404 and r.json()["ok"] is False
    # a routed action is still guarded
    assert c.post("/api/actions/jam", json={}).status_code == 401


def test_a_too_long_scenario_text_is_that_field_not_a_too_large_body(api):
    """The longest YAML text the schema allows fits the body limit, however it is escaped, so a
    longer one is refused as the field (422), not as a too-large body (413)."""
    c, spec = api
    schema = spec["components"]["schemas"]["ScenarioBody"]["properties"]["yaml"]
    assert schema["maxLength"] == MAX_YAML_CHARS
    assert len(json.dumps({"yaml": "\U0001f600" * MAX_YAML_CHARS})) < MAX_BODY_BYTES
    r = c.post("/api/actions/scenario", json={"yaml": "a" * (MAX_YAML_CHARS + 1)})
    assert r.status_code == 422 and r.json()["detail"].startswith("yaml"), r.text[:200]
