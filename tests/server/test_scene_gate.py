"""`server/scene_gate.py`: the 3-D view's websocket refuses a browser page of another origin
(403 before the upgrade) and relays the view's own page, an allowed origin and non-browser
clients to Viser, which listens on loopback only; the Viser client's files come through."""

from __future__ import annotations

import time

import httpx
import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from server.access import AccessPolicy
from server.app import Settings
from server.scene_gate import _sendable
from server.testing import LiveServer
from tests.server.conftest import s3_noisy

PROTOCOL = [f"viser-v{viser.__version__}"]
HMI = "http://hmi.example:3000"


@pytest.fixture(scope="module")
def live():
    access = AccessPolicy(allowed_origins=frozenset({HMI}))
    with LiveServer(Settings(scenario=s3_noisy(), port=0, viser_port=0, access=access)) as srv:
        yield srv


def _messages(port: int, origin: str | None, seconds: float = 2.0) -> int:
    """Open the view's websocket as `origin` (None: no Origin header); count what arrives."""
    n = 0
    with connect(
        f"ws://127.0.0.1:{port}/", origin=origin, subprotocols=PROTOCOL, max_size=None
    ) as ws:
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            ws.recv(timeout=seconds)
            n += 1
    return n


def test_another_origin_is_refused_before_the_upgrade(live):
    port = live.viser_port
    for origin in ("http://evil.example", "null", f"http://127.0.0.1:{port + 1}"):
        with pytest.raises(InvalidStatus) as got:
            connect(f"ws://127.0.0.1:{port}/", origin=origin, subprotocols=PROTOCOL)
        assert got.value.response.status_code == 403, origin
        assert b"origin" in got.value.response.body


def test_the_views_own_page_an_allowed_origin_and_plain_clients_get_the_scene(live):
    port = live.viser_port
    for origin in (f"http://127.0.0.1:{port}", HMI, None):
        assert _messages(port, origin) > 5, origin  # the scene's backlog, then live updates


def test_viser_itself_listens_on_loopback_on_another_port(live):
    inner = live.app.state.viser.get_port()
    assert inner != live.viser_port
    assert httpx.get(live.url + "/api/health").json()["viser_port"] == live.viser_port


def test_the_client_files_come_through(live):
    r = httpx.get(f"http://127.0.0.1:{live.viser_port}/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert b"<html" in r.content.lower()
    assert httpx.get(f"http://127.0.0.1:{live.viser_port}/no-such-file.js").status_code == 404


def test_close_codes_passed_on_are_sendable():
    assert _sendable(1000) == 1000 and _sendable(1008) == 1008 and _sendable(4000) == 4000
    assert _sendable(1006) == 1000 and _sendable(1005) == 1000
