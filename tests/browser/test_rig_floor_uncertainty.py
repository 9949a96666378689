"""The rig-floor page shows each target's hit probability and the guidance's ±, in Chromium.

Run paused after the bit passed the first target's depth: the page's cells carry the live
state's numbers (the probability within the scoring and the user's radius for every target
ahead, ±1σ next to DLS required and the tool face to set), the radii from the scenario, and
the first target's final probability at its depth.
"""

from __future__ import annotations

import math

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import load_scenario
from tests.browser.chromium import ARTIFACTS, ROOT, needs_chromium, open_page

pytestmark = needs_chromium


@pytest.fixture(scope="module")
def live():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    with LiveServer(Settings(scenario=sc, port=0, viser_port=None, speed=200.0)) as srv:
        yield srv


def _pct(p: float) -> str:
    return f"{100 * p:.0f} %"


def test_hit_probabilities_and_guidance_plus_minus_on_the_page(browser_ctx, live):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page, errors = open_page(browser_ctx)
    page.goto(live.url + "/")
    page.wait_for_selector("#feed-status.on")
    # the bit past T1's depth (its final probability shown), T2 and T3 ahead
    page.wait_for_function(
        "document.querySelector('#hits-passed').textContent.includes('T1')", timeout=120_000
    )
    r = httpx.post(f"{live.url}/api/actions/pause", json={}, timeout=30)
    assert r.status_code == 200, r.text
    st = httpx.get(f"{live.url}/api/state", timeout=10).json()
    page.wait_for_function(f"last && last.seq === {st['seq']}", timeout=10_000)
    page.screenshot(path=str(ARTIFACTS / "rig-floor-uncertainty.png"))

    sc = httpx.get(f"{live.url}/api/scenario", timeout=10).json()["scenario"]["hit"]
    assert page.inner_text("#hit-r") == f"{1000 * sc['scoring_radius_m']:.1f}"
    assert page.inner_text("#hit-r-user") == f"{1000 * sc['user_radius_m']:.1f}"

    hits = {h["index"]: h for h in st["frame"]["hits"]}
    ahead = [g for g in st["guidance"] if g["remaining"]]
    assert [g["index"] for g in ahead] == [1, 2]
    for g in ahead:
        cells = page.locator(f"#targets-body tr[data-target='{g['index'] + 1}'] td")
        texts = [cells.nth(i).inner_text() for i in range(cells.count())]
        assert len(texts) == 9, texts
        h = hits[g["index"]]
        assert not h["at_depth"]
        assert texts[8] == f"{_pct(h['probability'])}({_pct(h['probability_user'])})", (texts, h)
        s_dls = math.degrees(g["dls_required_std_rad_m"])
        s_tf = math.degrees(g["tool_face_std_rad"])
        assert s_dls > 0 and s_tf > 0
        assert f"{g['dls_required_deg_m']:.1f}±{s_dls:.1f}" in texts[1], texts[1]
        assert f"±{s_tf:.0f}" in texts[6], texts[6]
    # and under the dial, next to the tool face to set for the next target
    tf = st["tool_face"]
    g = next(x for x in st["guidance"] if x["index"] == tf["target_index"])
    dial = page.inner_text("#tf-req-pm")
    assert dial == f" ±{math.degrees(g['tool_face_std_rad']):.0f}°", dial
    t1 = hits[0]
    assert t1["at_depth"]
    passed = page.inner_text("#hits-passed")
    assert f"T1 {_pct(t1['probability'])} / {_pct(t1['probability_user'])}" in passed, passed
    assert not errors, errors
    page.close()
