"""Control needs the token when the service listens beyond loopback or a token is configured;
actions from another origin or not in JSON are refused; reads stay open."""

from __future__ import annotations

import pytest

from server.access import AccessPolicy, is_loopback, make_policy, normalise_origin, refusal
from server.cli import main

JSON = {"content-type": "application/json"}
TOKEN = "s3cret-token-for-tests"


def ask(policy, headers, path="/api/actions/pause", method="POST"):
    h = {"host": "127.0.0.1:8000", **{k.lower(): v for k, v in headers.items()}}
    return refusal(policy, method, path, h, "http")


# ----------------------------------------------------------------------------- the rules
@pytest.mark.parametrize(
    ("host", "loop"),
    [
        ("127.0.0.1", True),
        ("127.1.2.3", True),
        ("::1", True),
        ("[::1]", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("::", False),
        ("192.168.1.5", False),
        ("rig.example", False),
    ],
)
def test_loopback(host, loop):
    assert is_loopback(host) is loop


def test_policy_token_sources():
    assert not make_policy("127.0.0.1", env={}).token_required
    p = make_policy("0.0.0.0", env={})
    assert p.token_required and p.generated and len(p.token) >= 24
    assert make_policy("0.0.0.0", env={}).token != p.token  # random each start
    p = make_policy("127.0.0.1", env={"DRILLTWIN_TOKEN": TOKEN})
    assert p.token == TOKEN and not p.generated
    p = make_policy("0.0.0.0", token="given-token-1", env={"DRILLTWIN_TOKEN": TOKEN})
    assert p.token == "given-token-1"  # the option wins over the environment
    with pytest.raises(ValueError, match="--token"):
        make_policy("127.0.0.1", token="short", env={})


def test_origin_normalised():
    assert normalise_origin("HTTP://Rig.Example:80") == "http://rig.example"
    assert normalise_origin("https://a.b:8443/") == "https://a.b:8443"
    with pytest.raises(ValueError):
        normalise_origin("not an origin")


def test_reads_are_never_guarded():
    p = AccessPolicy(TOKEN)
    for path in ("/api/state", "/api/feed", "/api/deliverables/report.html", "/"):
        assert ask(p, {"origin": "http://evil.example"}, path=path, method="GET") is None


def test_foreign_origin_and_forms_refused_even_without_a_token():
    p = AccessPolicy()
    form = {"origin": "http://evil.example", "content-type": "application/x-www-form-urlencoded"}
    assert ask(p, form)[0] == 403
    assert ask(p, {**JSON, "origin": "http://evil.example"})[0] == 403
    assert ask(p, {**JSON, "origin": "null"})[0] == 403  # sandboxed frames, file: pages
    assert ask(p, {**JSON, "sec-fetch-site": "cross-site"})[0] == 403
    assert ask(p, {"content-type": "text/plain"})[0] == 415
    assert ask(p, {})[0] == 415
    assert ask(p, {**JSON, "origin": "http://127.0.0.1:8000"}) is None  # the page itself
    assert ask(p, JSON) is None  # curl, scripts: no Origin
    assert ask(p, {"content-type": "application/json; charset=utf-8"}) is None
    allowed = AccessPolicy(allowed_origins=frozenset({"http://hmi.rig:3000"}))
    assert ask(allowed, {**JSON, "origin": "http://hmi.rig:3000"}) is None


def test_token_rules():
    p = AccessPolicy(TOKEN)
    assert ask(p, JSON)[0] == 401
    assert ask(p, {**JSON, "authorization": "Bearer wrong-token"})[0] == 401
    assert ask(p, {**JSON, "authorization": f"Bearer {TOKEN}"}) is None
    assert ask(p, {**JSON, "x-drilltwin-token": TOKEN}) is None
    # a right token from a foreign origin is still refused
    assert ask(p, {**JSON, "authorization": f"Bearer {TOKEN}", "origin": "http://e.x"})[0] == 403


# ----------------------------------------------------------------------------- live service
def test_live_service_loopback_without_token(fresh):
    _, c = fresh(speed=50.0)
    r = c.post(
        "/api/actions/pause",
        content=b"x=1",
        headers={
            "origin": "http://evil.example",
            "content-type": "application/x-www-form-urlencoded",
        },
    )
    assert r.status_code == 403 and "origin" in r.json()["detail"]
    r = c.post("/api/actions/jam", content=b"", headers={"content-type": "text/plain"})
    assert r.status_code == 415 and "application/json" in r.json()["detail"]
    assert c.get("/api/state").json()["status"]["state"] == "running"  # nothing happened
    r = c.post("/api/actions/pause", json={})
    assert r.status_code == 200 and r.json()["status"]["state"] == "paused"


def test_live_service_with_token(fresh):
    srv, c = fresh(speed=50.0, access=AccessPolicy(TOKEN))
    r = c.post("/api/actions/speed", json={"speed": 20})
    assert r.status_code == 401 and "token" in r.json()["detail"]
    assert r.headers["www-authenticate"].startswith("Bearer")
    r = c.post("/api/actions/speed", json={"speed": 20}, headers={"authorization": "Bearer nope"})
    assert r.status_code == 401
    assert c.get("/api/state").status_code == 200  # reads stay open
    assert c.get("/api/health").json()["thread_alive"]
    r = c.post(
        "/api/actions/speed", json={"speed": 20}, headers={"authorization": f"Bearer {TOKEN}"}
    )
    assert r.status_code == 200 and r.json()["status"]["speed"] == 20


def test_openapi_documents_the_refusals(fresh):
    _, c = fresh()  # loopback, no token: 401 cannot happen, so it is not documented
    spec = c.get("/openapi.json").json()
    responses = spec["paths"]["/api/actions/jam"]["post"]["responses"]
    assert {"403", "415"} <= set(responses) and "401" not in responses
    _, c = fresh(access=AccessPolicy(TOKEN))
    op = c.get("/openapi.json").json()["paths"]["/api/actions/jam"]["post"]
    assert {"401", "403", "415"} <= set(op["responses"]) and op["security"]


def test_serve_rejects_a_short_token(capsys):
    assert main(["serve", "--token", "abc", "--port", "0"]) == 2
    assert "--token" in capsys.readouterr().err


def test_serve_help_names_the_token_options(capsys):
    with pytest.raises(SystemExit):
        main(["serve", "--help"])
    out = capsys.readouterr().out
    assert "--token" in out and "DRILLTWIN_TOKEN" in out and "--allow-origin" in out


def test_every_changing_method_under_api_is_guarded():
    p = AccessPolicy(TOKEN)
    for method, path in (("POST", "/api/plans"), ("DELETE", "/api/plans/1"), ("PUT", "/api/x")):
        assert ask(p, JSON, path=path, method=method)[0] == 401
        assert ask(AccessPolicy(), {"origin": "http://evil.example"}, path, method)[0] == 403
    assert ask(p, JSON, path="/api/plans", method="GET") is None
