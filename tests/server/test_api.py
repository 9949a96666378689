"""REST API of the live service: every endpoint, bad input → 4xx naming the field, and the
session still stepping afterwards."""

from __future__ import annotations

import json

import httpx

from server.schema import LiveState
from tests.server.conftest import wait_for

JSON = {"content-type": "application/json"}


def state(c: httpx.Client) -> dict:
    r = c.get("/api/state")
    assert r.status_code == 200
    return r.json()


def assert_stepping(c: httpx.Client) -> None:
    """The session advances: the same run's time grows, or the loop began the next run (whose
    time starts again from 0)."""

    def mark(s: dict) -> tuple[int, float]:
        return s["status"]["run_id"], s["t_s"]

    run0, t0 = mark(state(c))

    def advanced() -> bool:
        run, t = mark(state(c))
        return run != run0 or t > t0

    wait_for(advanced, timeout=10, what="the session to step")
    h = c.get("/api/health").json()
    assert h["thread_alive"] and h["stepping"]


def post(c: httpx.Client, path: str, body=None) -> httpx.Response:
    """An action as the page sends it: JSON, `{}` for actions without fields."""
    return c.post(f"/api/actions/{path}", json={} if body is None else body)


# ----------------------------------------------------------------------------- reads
def test_health(client):
    h = client.get("/api/health").json()
    assert h["status"] == "ok" and h["thread_alive"] and h["stepping"]
    assert isinstance(h["viser_port"], int) and h["viser_port"] > 0


def test_state_is_a_valid_live_state_and_advances(client):
    s1 = LiveState.model_validate(state(client))
    assert s1.frame is not None and s1.status.state == "running"
    assert s1.mode and s1.reason and s1.guidance
    assert_stepping(client)


def test_frames_since_pages_and_decimates(client):
    wait_for(lambda: state(client)["t_s"] > 5.0, what="5 s of frames")
    page = client.get("/api/frames", params={"since": -1, "limit": 10}).json()
    assert len(page["frames"]) == 10 and page["next_since"] is not None
    ts = [f["t_s"] for f in page["frames"]]
    assert ts == sorted(ts)
    nxt = client.get("/api/frames", params={"since": page["next_since"], "limit": 5}).json()
    assert nxt["frames"][0]["t_s"] > ts[-1]
    every = client.get("/api/frames", params={"since": -1, "limit": 3, "every": 10}).json()
    gaps = [b["t_s"] - a["t_s"] for a, b in zip(every["frames"], every["frames"][1:], strict=False)]
    assert all(abs(g - 1.0) < 1e-6 for g in gaps)  # every 10th tick of 0.1 s


def test_frames_bad_query(client):
    r = client.get("/api/frames", params={"limit": 0})
    assert r.status_code == 422 and "limit" in r.json()["detail"]
    r = client.get("/api/frames", params={"since": "soon"})
    assert r.status_code == 422 and "since" in r.json()["detail"]


def test_scenario_and_options(client):
    d = client.get("/api/scenario").json()
    assert d["scenario"]["name"] == "s3-competition-noisy"
    assert "pid" in d["available"]["controllers"]
    assert "spline" in d["available"]["path_methods"]
    assert 5.1 in d["available"]["bent_angles_deg"]
    assert "s3-jam" in d["available"]["scenarios"]


def test_summary_so_far(client):
    d = client.get("/api/summary").json()
    assert d["state"] == "running"
    assert d["summary"]["scenario"] == "s3-competition-noisy"
    assert d["summary"]["sim_time_s"] > 0
    json.dumps(d, allow_nan=False)


def test_schema_and_openapi(client):
    s = client.get("/api/schema").json()
    assert {"frame", "guidance", "live_state"} <= set(s)
    assert "wob_n" in s["frame"]["properties"]
    paths = client.get("/openapi.json").json()["paths"]
    for p in (
        "/api/health",
        "/api/state",
        "/api/frames",
        "/api/scenario",
        "/api/summary",
        "/api/feed",
        "/api/actions/start",
        "/api/actions/pause",
        "/api/actions/resume",
        "/api/actions/reset",
        "/api/actions/speed",
        "/api/actions/jam",
        "/api/actions/bent-angle",
        "/api/actions/targets",
        "/api/actions/controller",
        "/api/actions/path-method",
        "/api/actions/scenario",
    ):
        assert p in paths, p


def test_page_is_served(client):
    r = client.get("/")
    assert r.status_code == 200 and "Jam drilling" in r.text
    assert client.get("/app.js").status_code == 200
    assert client.get("/style.css").status_code == 200


def test_feed_sends_full_state_then_consecutive_updates(live):
    got = []
    with (
        httpx.Client(base_url=live.url, timeout=10.0) as c,
        c.stream("GET", "/api/feed") as r,
    ):
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if line.startswith("data: "):
                got.append(json.loads(line[6:]))
                if len(got) == 6:
                    break
    LiveState.model_validate(got[0])
    seqs = [g["seq"] for g in got]
    assert seqs == list(range(seqs[0], seqs[0] + 6))
    assert got[-1]["t_s"] > got[0]["t_s"]


# ----------------------------------------------------------------------------- bad input
def test_speed_bounds_malformed_json_and_extra_fields(client):
    for bad in (0, 1e6, -5, "fast", None):
        r = post(client, "speed", {"speed": bad})
        assert r.status_code == 422, bad
        assert "speed" in r.json()["detail"]
    r = client.post(
        "/api/actions/speed", content=b'{"speed": ', headers={"content-type": "application/json"}
    )
    assert r.status_code == 400 and "malformed JSON" in r.json()["detail"]
    r = post(client, "speed", {"speed": 50, "turbo": True})
    assert r.status_code == 422 and "turbo" in r.json()["detail"]
    r = post(client, "speed", {})
    assert r.status_code == 422 and "speed" in r.json()["detail"]
    assert_stepping(client)


def test_speed_sets_and_is_reported(client):
    r = post(client, "speed", {"speed": 120})
    assert r.status_code == 200 and r.json()["status"]["speed"] == 120
    assert post(client, "speed", {"speed": 100}).status_code == 200


def test_targets_outside_the_envelope(client):
    r = post(client, "targets", {"targets": [[0.5, 0.0, 0.2], [0.6, 0.0, 0.5]]})
    assert r.status_code == 422
    msg = r.json()["detail"]
    assert "envelope" in msg and "target 1" in msg
    r = post(client, "targets", {"targets": [[0.0, 0.0]]})
    assert r.status_code == 422 and "targets" in r.json()["detail"]
    r = post(client, "targets", {"targets": []})
    assert r.status_code == 422 and "targets" in r.json()["detail"]
    assert_stepping(client)


def test_unknown_controller_and_path_method(client):
    r = post(client, "controller", {"kind": "fuzzy"})
    assert r.status_code == 422
    assert "kind" in r.json()["detail"] and "pid" in r.json()["detail"]
    r = post(client, "path-method", {"method": "freehand"})
    assert r.status_code == 422
    assert "method" in r.json()["detail"] and "spline" in r.json()["detail"]
    assert_stepping(client)


def test_bad_scenarios(client):
    r = post(client, "scenario", {"name": "nope"})
    assert r.status_code == 404 and "name" in r.json()["detail"]
    r = post(client, "scenario", {})
    assert r.status_code == 422 and "exactly one" in r.json()["detail"]
    r = post(client, "scenario", {"scenario": {"targets": [[0, 0, 0.3]], "bha": {"bent": 5}}})
    assert r.status_code == 422 and "bha.bent" in r.json()["detail"]
    r = post(client, "scenario", {"yaml": "targets: [[0, 0, 0.3]\n"})
    assert r.status_code == 422 and "yaml" in r.json()["detail"]
    r = post(client, "bent-angle", {"bent_angle_deg": 7.0})
    assert r.status_code == 422 and "bent_angle_deg" in r.json()["detail"]
    assert client.post("/api/actions/warp", headers=JSON).status_code == 404
    assert_stepping(client)


def test_start_pause_resume_conflicts(client):
    assert post(client, "start").status_code == 409
    assert post(client, "resume").status_code == 409
    r = post(client, "pause")
    assert r.status_code == 200 and r.json()["status"]["state"] == "paused"
    assert post(client, "pause").status_code == 409
    t0 = state(client)["t_s"]
    wait_for(lambda: state(client)["status"]["state"] == "paused", what="paused")
    assert state(client)["t_s"] == t0
    assert post(client, "resume").status_code == 200
    assert_stepping(client)


# ----------------------------------------------------------------------------- actions
def test_jam_drilling_runs_the_safety_sequence_and_recovers(fresh):
    _, c = fresh(speed=100.0, autostart=False)
    assert post(c, "jam").status_code == 409  # not started: not drilling
    assert post(c, "start").status_code == 200

    def drilling():
        s = state(c)
        return (
            s["frame"] is not None and s["frame"]["on_bottom"] and s["mode"] == "VERTICAL_DRILLING"
        )

    wait_for(drilling, what="vertical drilling")
    wait_for(lambda: post(c, "jam").status_code == 200, what="jam accepted")

    def safety_seen():
        s = state(c)
        return any(t["reason"].startswith("safety:") for t in s["recent_transitions"]) and s

    s = wait_for(safety_seen, what="the safety sequence")
    assert any(a["code"] == "safety" for a in s["alarms"]) or s["mode"] == "VERTICAL_DRILLING"
    wait_for(
        lambda: (
            state(c)["mode"] == "VERTICAL_DRILLING"
            and not any(a["code"] == "safety" for a in state(c)["alarms"])
        ),
        timeout=30,
        what="drilling again",
    )
    assert_stepping(c)


def test_bent_angle_before_and_after_kickoff(fresh):
    _, c = fresh(speed=200.0)
    r = post(c, "bent-angle", {"bent_angle_deg": 6.0})
    assert r.status_code == 200 and r.json()["status"]["bent_angle_deg"] == 6.0
    wait_for(lambda: state(c)["mode"] == "DIRECTIONAL_DRILLING", timeout=40, what="kick-off")
    r = post(c, "bent-angle", {"bent_angle_deg": 8.0})
    assert r.status_code == 409
    assert "kick-off" in r.json()["detail"] and "DIRECTIONAL_DRILLING" in r.json()["detail"]
    assert not state(c)["status"]["bent_angle_change_allowed"]
    assert_stepping(c)


def test_demo_switch_allows_bent_angle_any_time(fresh):
    _, c = fresh(speed=200.0, demo=True)
    wait_for(lambda: state(c)["mode"] == "DIRECTIONAL_DRILLING", timeout=40, what="kick-off")
    r = post(c, "bent-angle", {"bent_angle_deg": 8.0})
    assert r.status_code == 200 and r.json()["status"]["bent_angle_deg"] == 8.0


def test_rebuilding_actions_start_new_runs(fresh):
    _, c = fresh(speed=50.0)
    run0 = state(c)["status"]["run_id"]
    r = post(c, "targets", {"targets": [[0.0, 0.0, 0.2], [0.05, 0.04, 0.5], [0.15, 0.13, 0.8]]})
    assert r.status_code == 200, r.text
    assert r.json()["status"]["run_id"] == run0 + 1
    assert client_scenario(c)["targets"][2] == [0.15, 0.13, 0.8]
    r = post(c, "path-method", {"method": "circle"})
    assert r.status_code == 200 and r.json()["status"]["path_method"] == "circle"
    r = post(c, "controller", {"kind": "pid"})
    assert r.status_code == 200 and r.json()["status"]["controller"] == "pid"
    r = post(c, "scenario", {"name": "s3-jam"})
    assert r.status_code == 200 and r.json()["status"]["scenario"] == "s3-jam"
    yaml_text = "name: tiny\ntargets:\n  - [0.0, 0.0, 0.2]\n  - [0.05, 0.0, 0.4]\n"
    r = post(c, "scenario", {"yaml": yaml_text})
    assert r.status_code == 200 and r.json()["status"]["scenario"] == "tiny"
    r = post(c, "reset", {"seed": 7, "start": False})
    assert r.status_code == 200
    s = state(c)["status"]
    assert s["state"] == "idle" and s["seed"] == 7
    assert post(c, "start").status_code == 200
    assert_stepping(c)


def client_scenario(c: httpx.Client) -> dict:
    return c.get("/api/scenario").json()["scenario"]


def test_session_still_stepping_after_everything(client):
    assert_stepping(client)
    h = client.get("/api/health").json()
    assert h["status"] == "ok"


def test_deliverable_downloads(client):
    r = client.get("/api/deliverables/survey.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert r.text.startswith("#") and "attachment" in r.headers["content-disposition"]
    r = client.get("/api/deliverables/report.html", timeout=60)
    assert r.status_code == 200 and "<html" in r.text.lower()
    assert_stepping(client)


# ----------------------------------------------------------------------------- replay seek
def test_seek_in_a_replay(fresh):
    """POST /api/actions/seek: the replay plays on from t, with the Frames before t already
    played (the history and the state as if it had played there); backwards too; bad input
    is a 422 naming the field; a simulated run refuses it."""
    from server.schema import frame_to_wire
    from sim_core.playback import FramePlayer
    from sim_core.twin import Twin
    from tests.server.conftest import s3_noisy

    twin = Twin(s3_noisy(), seed=4)
    frames = [twin.step() for _ in range(800)]
    wire = [frame_to_wire(f) for f in frames]
    _, c = fresh(runner=FramePlayer(twin.info, frames), speed=1.0)
    st = state(c)["status"]
    assert st["replay"] == {"start_s": 0.0, "end_s": frames[-1].t_s}
    assert post(c, "pause").status_code == 200
    for k in (500, 120):  # forwards, then back
        r = post(c, "seek", {"t_s": frames[k].t_s})
        assert r.status_code == 200, r.text
        s = wait_for(lambda k=k: (x := state(c))["status"]["tick"] == k and x, what="the seek")
        assert s["status"]["state"] == "paused" and s["frame"] == wire[k - 1]
        page = c.get("/api/frames?since=-1&limit=1000").json()
        assert page["frames"] == wire[:k]
    assert post(c, "resume").status_code == 200
    wait_for(lambda: state(c)["status"]["tick"] > 125, what="playing on")
    page = c.get("/api/frames?since=-1&limit=1000").json()
    assert page["frames"] == wire[: len(page["frames"])]
    for body, field in (
        ({"t_s": 1e4}, "outside the recording"),
        ({"t_s": -1.0}, "t_s"),
        ({"t_s": "x"}, "t_s"),
        ({}, "t_s"),
    ):
        r = post(c, "seek", body)
        assert r.status_code == 422 and field in r.text, (body, r.text)
    _, sim = fresh()
    r = post(sim, "seek", {"t_s": 1.0})
    assert r.status_code == 409 and "only a replayed recording can seek" in r.text
