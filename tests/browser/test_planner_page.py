"""The planner page in real headless Chromium (Debian's /usr/bin/chromium via Playwright): reach
it from the rig-floor page, type targets, pick a small set of options, watch the rows arrive
and the ranking settle, load the recommended option into the twin."""

from __future__ import annotations

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import load_scenario
from tests.browser.chromium import ARTIFACTS, ROOT, needs_chromium

pytestmark = [*needs_chromium, pytest.mark.slow]

TARGETS = "0, 0, 0.2\n0.07, 0, 0.5\n0.2, 0.05, 0.8"


@pytest.fixture(scope="module")
def live():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    with LiveServer(
        Settings(scenario=sc, port=0, viser_port=None, speed=5.0, plan_workers=1)
    ) as srv:
        yield srv


def _only(page, selector: str, values: list[str]) -> None:
    for box in page.query_selector_all(f"{selector} input"):
        box.set_checked(box.get_attribute("value") in values)


def test_targets_in_rows_appear_load_into_the_twin(browser_ctx, live):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page = browser_ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(live.url + "/")
    page.click("#link-planner")
    page.wait_for_selector("#bent-angles input")
    page.fill("#targets", TARGETS)
    _only(page, "#bent-angles", ["5.1", "6"])
    _only(page, "#paths", ["spline"])
    _only(page, "#controllers", ["pid"])
    page.fill("#seeds", "2")
    page.fill("#screen-seeds", "1")
    page.fill("#top-k", "1")
    page.click("#start")
    # rows arrive while the plan runs, then the ranking settles with a recommendation
    page.wait_for_selector("#ranking tbody tr", timeout=300_000)
    page.wait_for_function(
        "document.querySelector('#status').dataset.status === 'done'", timeout=400_000, polling=500
    )
    rows = page.query_selector_all("#ranking tbody tr")
    assert len(rows) == 2
    assert rows[0].get_attribute("class").startswith("confirmed")
    best = rows[0].get_attribute("data-option")
    assert best == "6deg-spline-pid"  # the 5.1° BHA cannot reach S3's second target
    assert "Recommended: 6deg-spline-pid" in page.inner_text("#recommended")
    page.wait_for_selector("#fig-dist:not([hidden])")
    page.screenshot(path=str(ARTIFACTS / "planner.png"), full_page=True)
    # load into the twin: the live session now drills the plan's scenario
    rows[0].query_selector("button.load").click()
    page.wait_for_function("document.querySelector('#loaded').dataset.option === '6deg-spline-pid'")
    sc = httpx.get(live.url + "/api/scenario", timeout=10).json()["scenario"]
    assert sc["name"] == "plan-6deg-spline-pid" and sc["bha"]["bent_angle_deg"] == 6.0
    assert not errors, errors
    page.close()
