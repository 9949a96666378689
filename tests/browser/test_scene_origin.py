"""The 3-D view's websocket in real Chromium: the view's own page opens it; a page of another
origin (here the rig-floor page, another port) is refused by the gate, and cannot go round it
to Viser's own loopback port either (a port browsers do not open). See server/scene_gate.py."""

from __future__ import annotations

import pytest
import viser
from websockets.sync.client import connect

from server.app import Settings
from server.scene_gate import BROWSER_BLOCKED_PORTS
from server.testing import LiveServer
from tests.browser.chromium import needs_chromium
from tests.server.conftest import s3_noisy

pytestmark = needs_chromium
PROTOCOL = f"viser-v{viser.__version__}"
OPEN_WS = """([url, proto]) => new Promise((done) => {
  const ws = new WebSocket(url, [proto]);
  ws.onopen = () => { ws.close(); done("open"); };
  ws.onerror = () => done("error");
  setTimeout(() => done("timeout"), 15000);
})"""


@pytest.fixture(scope="module")
def live():
    with LiveServer(Settings(scenario=s3_noisy(), port=0, viser_port=0, speed=5.0)) as srv:
        yield srv


def test_only_the_views_own_page_opens_its_websocket(browser_ctx, live):
    public = f"ws://127.0.0.1:{live.viser_port}/"
    inner_port = live.app.state.viser.get_port()
    page = browser_ctx.new_page()
    page.goto(f"http://127.0.0.1:{live.viser_port}/")
    assert page.evaluate(OPEN_WS, [public, PROTOCOL]) == "open"
    page.goto(live.url + "/")  # another origin: the rig-floor page's port
    assert page.evaluate(OPEN_WS, [public, PROTOCOL]) == "error"
    inner = f"ws://127.0.0.1:{inner_port}/"
    with connect(inner, subprotocols=[PROTOCOL]):  # Viser is there (the gate's way in) ...
        pass
    if inner_port not in BROWSER_BLOCKED_PORTS:
        pytest.skip(f"every browser-blocked port was taken: Viser is on {inner_port}")
    assert page.evaluate(OPEN_WS, [inner, PROTOCOL]) == "error"  # ... but no page gets there
    page.close()
