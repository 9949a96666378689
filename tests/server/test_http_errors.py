"""The REST answers agree with the OpenAPI document: every refusal is the documented JSON shape,
400 and 422 are documented, OPTIONS and 405 carry `Allow`, request bodies are strictly typed and
the JSON Schema states every bound the validation applies."""

from __future__ import annotations

import jsonschema
import pytest

from server.schema import ErrorReply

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
