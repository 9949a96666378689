"""The planner page in real headless Chromium (Debian's /usr/bin/chromium via Playwright), on a
service with a control token configured: reach it from the rig-floor page, type targets, pick a
small set of options; starting the plan is refused with 401 and the page asks for the token once
(then every change sends it); watch the rows arrive and the ranking settle, show the best
options' paths in the 3-D view, load the recommended option into the twin (its run starts)."""

from __future__ import annotations

import httpx
import pytest

from server.access import make_policy
from server.app import Settings
from server.planner.scene import ROOT_NODE
from server.testing import LiveServer
from sim_core.config import load_scenario
from tests.browser.chromium import ARTIFACTS, ROOT, needs_chromium, open_page
from tests.server.conftest import wait_for

pytestmark = [*needs_chromium, pytest.mark.slow]

TARGETS = "0, 0, 0.2\n0.07, 0, 0.5\n0.2, 0.05, 0.8"
TOKEN = "planner-page-token-7"


@pytest.fixture(scope="module")
def live():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    settings = Settings(
        scenario=sc,
        port=0,
        viser_port=0,
        speed=5.0,
        plan_workers=1,
        autostart=False,
        access=make_policy("127.0.0.1", token=TOKEN),
    )
    with LiveServer(settings) as srv:
        yield srv


def _only(page, selector: str, values: list[str]) -> None:
    for box in page.query_selector_all(f"{selector} input"):
        box.set_checked(box.get_attribute("value") in values)


def test_targets_in_rows_appear_load_into_the_twin(browser_ctx, live):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page, errors = open_page(browser_ctx)
    asked: list[str] = []

    def answer(dialog) -> None:  # the page asks for the control token (window.prompt)
        asked.append(dialog.message)
        dialog.accept(TOKEN)

    page.on("dialog", answer)
    refused = httpx.post(live.url + "/api/plans", json={"targets": [[0, 0, 0.2]]}, timeout=10)
    assert refused.status_code == 401  # the token is really needed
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
    page.click("#start")  # 401 → the page asks for the token, then starts the plan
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
    # the best options' paths in the 3-D view: both options drawn, labelled, best first
    page.fill("#show-3d-top", "2")
    page.check("#show-3d")
    page.wait_for_function(
        "document.querySelector('#shown-3d').dataset.drawn === '6deg-spline-pid 5.1deg-spline-pid'",
        timeout=20_000,
        polling=500,
    )
    names = set(live.app.state.viser.scene._handle_from_node_name)
    assert {f"{ROOT_NODE}/1/reference", f"{ROOT_NODE}/1/run", f"{ROOT_NODE}/2/label"} <= names
    page.screenshot(path=str(ARTIFACTS / "planner.png"), full_page=True)
    # load into the twin: the live session now drills the plan's scenario, started
    assert httpx.get(live.url + "/api/state", timeout=10).json()["status"]["state"] == "idle"
    rows[0].query_selector("button.load").click()
    page.wait_for_function("document.querySelector('#loaded').dataset.option === '6deg-spline-pid'")
    sc = httpx.get(live.url + "/api/scenario", timeout=10).json()["scenario"]
    assert sc["name"] == "plan-6deg-spline-pid" and sc["bha"]["bent_angle_deg"] == 6.0
    state = wait_for(
        lambda: (
            (st := httpx.get(live.url + "/api/state", timeout=10).json()["status"])["tick"] and st
        ),
        timeout=60,
        what="the plan's run stepping",
    )  # the page started the run (the twin was idle)
    assert state["state"] == "running" and state["scenario"] == "plan-6deg-spline-pid", state
    assert len(asked) == 1 and "token" in asked[0].lower(), asked  # asked once, then kept
    assert not errors, errors
    page.close()
