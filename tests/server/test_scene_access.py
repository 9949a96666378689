"""The Viser panel: its buttons need the control token when one is required (per browser tab),
and the share button is off."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import viser

from server.access import AccessPolicy
from server.scene import Scene
from server.session import Session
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
    monkeypatch.setattr(session, "call", lambda kind, **kw: calls.append(kind) or None)
    assert not scene.may_control(None) and not scene.may_control(7)
    notes = click(scene.b_jam, 7)
    assert calls == [] and "refused" in notes[0][0] and "token" in notes[0][1]
    assert not scene.unlock(7, "wrong-token") and not scene.may_control(7)
    assert scene.unlock(7, f" {TOKEN} ")  # the tab's "Unlock controls" with the right token
    assert scene.may_control(7) and not scene.may_control(8)
    with pytest.raises(AttributeError):  # the fake `call` returns None: it was reached
        click(scene.b_jam, 7)
    assert calls == ["jam"]
