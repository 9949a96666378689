"""The Viser panel: its buttons need the control token when one is required (per browser tab),
and the share button is off."""

from __future__ import annotations

import concurrent.futures
from types import SimpleNamespace

import pytest
import viser

from server.access import AccessPolicy
from server.scene import Scene
from server.session import ActionResult, Session
from tests.server.conftest import s3_noisy

TOKEN = "panel-token-1234"


@pytest.fixture
def scene_with(monkeypatch):
    made = []
    themes: list[dict] = []
    real = viser._gui_api.GuiApi.configure_theme

    def spy(self, **kw):
        themes.append(kw)
        return real(self, **kw)

    monkeypatch.setattr(viser._gui_api.GuiApi, "configure_theme", spy)

    def make(access: AccessPolicy):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        session = Session(s3_noisy(), autostart=False)
        made.append(server)
        return Scene(server, session, access), session, themes

    yield make
    for s in made:
        s.stop()


def click(handle, client_id):
    """Press a GUI button as the Viser client `client_id` would (its callbacks, in order)."""
    notes = []
    client = SimpleNamespace(client_id=client_id, add_notification=lambda *a, **k: notes.append(a))
    for cb in handle._impl.update_cb:
        cb(SimpleNamespace(client=client, client_id=client_id, target=handle))
    return notes


def test_share_button_off(scene_with):
    _, _, themes = scene_with(AccessPolicy())
    assert themes and themes[-1]["show_share_button"] is False


def test_panel_open_on_loopback_without_token(scene_with):
    scene, session, _ = scene_with(AccessPolicy())
    assert scene.may_control(None) and scene.may_control(7)


def test_panel_locked_until_the_tab_gives_the_token(scene_with, monkeypatch):
    scene, session, _ = scene_with(AccessPolicy(TOKEN))
    calls = []

    def submit(kind, **kw):
        calls.append(kind)
        fut = concurrent.futures.Future()
        fut.set_result(ActionResult(True, 200, f"{kind} done"))
        return fut

    monkeypatch.setattr(session, "submit", submit)
    assert not scene.may_control(None) and not scene.may_control(7)
    notes = click(scene.b_jam, 7)
    assert calls == [] and "refused" in notes[0][0] and "token" in notes[0][1]
    assert not scene.unlock(7, "wrong-token") and not scene.may_control(7)
    assert scene.unlock(7, f" {TOKEN} ")  # the tab's "Unlock controls" with the right token
    assert scene.may_control(7) and not scene.may_control(8)
    notes = click(scene.b_jam, 7)
    assert calls == ["jam"] and notes[0][1] == "jam done"


def test_server_side_slider_updates_run_no_action(scene_with, monkeypatch):
    """The session thread sets the slider to follow the speed; viser then calls the slider's
    callbacks on that same thread. They must not submit (let alone wait for) an action."""
    scene, session, _ = scene_with(AccessPolicy())
    calls = []
    monkeypatch.setattr(session, "submit", lambda kind, **kw: calls.append(kind))
    monkeypatch.setattr(session, "call", lambda kind, **kw: calls.append(kind))
    session.speed = 57.38
    scene.s_speed.value = 57  # what _show_status does on the session thread
    assert calls == []


def test_speed_with_the_scene_attached_never_freezes_the_session():
    """Issue reproducer: a speed the integer slider cannot show froze the session ~10 s."""
    import time

    import httpx

    from server.app import Settings
    from server.testing import LiveServer

    with LiveServer(Settings(scenario=s3_noisy(), port=0, viser_port=0, speed=20.0)) as srv:
        c = httpx.Client(base_url=srv.url, timeout=15.0)
        t0 = time.monotonic()
        r = c.post("/api/actions/speed", json={"speed": 57.38})
        assert r.status_code == 200 and time.monotonic() - t0 < 5.0
        last, stalls = c.get("/api/state").json()["t_s"], 0
        for _ in range(8):  # 4 s: the simulated time moves in every half second
            time.sleep(0.5)
            now = c.get("/api/state").json()["t_s"]
            stalls += now <= last
            last = now
        assert stalls == 0
        assert c.get("/api/state").json()["status"]["speed"] == 57.38  # not the slider's 57
        c.close()


def test_a_locked_tab_cannot_toggle_the_candidate_paths(scene_with):
    """A refused toggle is reported and the checkbox goes back to what is shown."""
    scene, _, _ = scene_with(AccessPolicy(TOKEN))
    shown = scene.candidates.wanted.show
    scene.c_cand.value = not shown  # the tab ticked it; the callbacks run with its client
    notes = click(scene.c_cand, 7)
    assert "refused" in notes[0][0]
    assert scene.candidates.wanted.show == shown and scene.c_cand.value == shown
    assert scene.unlock(7, TOKEN)
    scene.c_cand.value = not shown
    click(scene.c_cand, 7)
    assert scene.candidates.wanted.show == (not shown)
