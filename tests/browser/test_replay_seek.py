"""Seeking in a replayed recording from the rig-floor page, in real headless Chromium.

A replay shows the seek control (a time slider and "seek to t"); typing a time and pressing
Seek, or moving the slider, plays on from there (the page's clock and the server's state
agree); a simulated run does not show the control.
"""

from __future__ import annotations

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import load_scenario
from sim_core.playback import FramePlayer
from sim_core.twin import Twin
from tests.browser.chromium import ARTIFACTS, ROOT, cdp_screenshot, needs_chromium, open_page

pytestmark = needs_chromium
N_FRAMES = 1500  # 150 s of the run


@pytest.fixture(scope="module")
def replay():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    twin = Twin(sc, seed=5)
    frames = [twin.step() for _ in range(N_FRAMES)]
    settings = Settings(
        scenario=sc, port=0, viser_port=None, speed=1.0, runner=FramePlayer(twin.info, frames)
    )
    with LiveServer(settings) as srv:
        yield srv, frames


def _state(url: str) -> dict:
    return httpx.get(url + "/api/state", timeout=10).json()


def _clock_s(page) -> float:
    m, s = page.inner_text("#elapsed").strip().split(":")
    return 60 * int(m) + int(s)


def test_seek_from_the_page(browser_ctx, replay):
    srv, frames = replay
    page, errors = open_page(browser_ctx)
    page.goto(srv.url + "/")
    page.wait_for_selector("#feed-status.on")
    page.wait_for_selector("#seek-box", state="visible")
    assert float(page.get_attribute("#seek", "max")) == pytest.approx(frames[-1].t_s)

    # "seek to t": type a time, press Seek
    page.fill("#seek-t", "100")
    page.click("#btn-seek")
    page.wait_for_function("document.querySelector('#toast').textContent.startsWith('seek')")
    page.wait_for_function("document.querySelector('#elapsed').textContent.startsWith('01:4')")
    st = _state(srv.url)
    assert 100.0 <= st["t_s"] < 110.0 and st["status"]["run_id"] == 1
    assert 100.0 <= _clock_s(page) < 110.0
    assert float(page.input_value("#seek")) >= 100.0  # the slider follows the replay

    # the slider, moved back as a user drags it (value, then the change event)
    page.eval_on_selector(
        "#seek", "(el) => { el.value = '30'; el.dispatchEvent(new Event('change')); }"
    )
    page.wait_for_function("document.querySelector('#elapsed').textContent.startsWith('00:3')")
    st = _state(srv.url)
    assert 30.0 <= st["t_s"] < 40.0 and st["status"]["run_id"] == 2
    assert "00:3" in page.inner_text("#seek-pos")

    # a time outside the recording is refused, with the reason on the page
    page.fill("#seek-t", "9999")
    page.click("#btn-seek")
    page.wait_for_function("document.querySelector('#toast').textContent.includes('outside')")
    assert _state(srv.url)["status"]["run_id"] == 2
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    cdp_screenshot(browser_ctx, page, ARTIFACTS / "rig_floor_replay_seek.png")
    assert errors == []
    page.close()


def test_a_simulated_run_has_no_seek_control(browser_ctx):
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    with LiveServer(Settings(scenario=sc, port=0, viser_port=None, speed=5.0)) as srv:
        page = browser_ctx.new_page()
        page.goto(srv.url + "/")
        page.wait_for_selector("#feed-status.on")
        page.wait_for_function("document.querySelector('#run-state').textContent === 'running'")
        assert not page.is_visible("#seek-box")
        page.close()
