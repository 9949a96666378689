"""The rig-floor page and the 3-D view in real headless Chromium (Debian's /usr/bin/chromium,
driven by Playwright; never a downloaded browser).

Open the page, see the numbers change live, click "Jam drilling", see the state go into the
safety sequence and come back to drilling; open the Viser client and save a screenshot.
Screenshots go to test-artifacts/ (or $DRILLTWIN_ARTIFACTS).
"""

from __future__ import annotations

import time

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import load_scenario
from tests.browser.chromium import ARTIFACTS, ROOT, cdp_screenshot, needs_chromium, open_page

pytestmark = needs_chromium


@pytest.fixture(scope="module")
def live():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    with LiveServer(Settings(scenario=sc, port=0, viser_port=0, speed=20.0)) as srv:
        yield srv


def _text(page, sel: str) -> str:
    return page.inner_text(sel).strip()


def test_rig_floor_live_numbers_and_jam_recovery(browser_ctx, live):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page, errors = open_page(browser_ctx)
    page.goto(live.url + "/")
    page.wait_for_selector("#feed-status.on")

    # the numbers change live
    first = (_text(page, "#elapsed"), _text(page, "#hm"), _text(page, "#md"))
    page.wait_for_function(
        "([e, h]) => document.querySelector('#elapsed').textContent !== e"
        " && document.querySelector('#hm').textContent !== h",
        arg=[first[0], first[1]],
    )
    assert _text(page, "#wob") != "—"
    assert page.get_attribute("#link-3d", "href").endswith(f":{live.viser_port}/")

    # drilling on bottom, then jam: the supervisor runs the safety sequence and comes back
    page.wait_for_function("document.querySelector('#mode').textContent === 'VERTICAL DRILLING'")
    page.wait_for_function("!document.querySelector('#btn-jam').disabled")
    deadline = time.monotonic() + 20
    while True:  # on bottom needs a moment after the mode starts: retry until accepted
        page.click("#btn-jam")
        page.wait_for_function("document.querySelector('#toast').textContent !== ''")
        if "stalled" in _text(page, "#toast"):
            break
        assert time.monotonic() < deadline, _text(page, "#toast")
        page.evaluate("document.querySelector('#toast').textContent = ''")
        time.sleep(0.3)
    page.wait_for_selector("#transitions li.safety", timeout=30_000)
    page.wait_for_selector(".mode-box.safety, #alarms [data-code=safety]", timeout=30_000)
    page.screenshot(path=str(ARTIFACTS / "rig-floor-safety.png"))
    page.wait_for_function(
        "document.querySelector('#mode').textContent === 'VERTICAL DRILLING'"
        " && !document.querySelector('#alarms [data-code=safety]')",
        timeout=40_000,
    )
    log = _text(page, "#transitions")
    assert "safety:" in log and "VERTICAL DRILLING" in log.splitlines()[0]
    page.screenshot(path=str(ARTIFACTS / "rig-floor.png"))
    assert not errors, errors
    page.close()


# Every uPlot chart of the panel (viser's own test hook): title, scales, the x data's ends.
CHARTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({ chart }) => ({
  title: chart.root.querySelector('.u-title')?.textContent,
  scales: Object.fromEntries(Object.entries(chart.scales).map(([k, s]) => [k, [s.min, s.max]])),
  x: [chart.data[0][0], chart.data[0][chart.data[0].length - 1]],
}))"""


def test_viser_client_screenshot_legend_plots_and_a_clean_console(browser_ctx, live):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page = browser_ctx.new_page()
    console: list[str] = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}"))
    page.on("pageerror", lambda e: console.append(f"pageerror: {e}"))
    page.goto(f"http://127.0.0.1:{live.viser_port}/")
    page.wait_for_selector("canvas", timeout=30_000)
    # the panel's status text is there: the client is connected and has the scene state
    # (poll on a timer: animation frames are slow with a software-rendered live scene)
    page.wait_for_function(
        "document.body.innerText.includes('bent angle')", timeout=30_000, polling=250
    )
    time.sleep(5.0)  # the canvas fades in; let the software renderer draw a few frames
    png = cdp_screenshot(browser_ctx, page, ARTIFACTS / "viser-scene.png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 30_000  # a rendered scene
    text = page.inner_text("body")
    for words in ("true path", "estimated path", "reference path", "targets"):
        assert words in text, words

    # a new run while the client watches, then the plots a few seconds into it
    assert httpx.post(f"{live.url}/api/actions/reset", json={}, timeout=30).status_code == 200
    time.sleep(6.0)
    charts = page.evaluate(CHARTS)
    assert {c["title"] for c in charts} >= {"WOB", "ROP", "State timeline"}, charts
    for c in charts:
        for key, (lo, hi) in c["scales"].items():
            assert lo is not None and hi is not None and lo < hi, (c["title"], key, lo, hi)
    timeline = next(c for c in charts if c["title"] == "State timeline")
    assert timeline["scales"]["x"][0] <= 0.0 and timeline["x"][1] <= timeline["scales"]["x"][1]
    page.evaluate(
        "Object.values(window.__viserTestpoints.uplots).at(-1).chart.root.scrollIntoView()"
    )
    time.sleep(1.0)
    cdp_screenshot(browser_ctx, page, ARTIFACTS / "viser-plots.png")
    page.close()
    bad = [m for m in console if "Invalid array length" in m or m.startswith("pageerror")]
    assert not bad, bad


def test_shadow_residuals_are_plotted(browser_ctx, live):
    page, errors = open_page(browser_ctx)
    page.goto(live.url + "/")
    page.wait_for_selector("#shadow-box:not([hidden])")
    page.wait_for_function(
        "document.querySelectorAll('#shadow-body tr').length === 4 && [...document"
        ".querySelectorAll('#shadow-body polyline')].every(p => p.getAttribute('points')"
        ".split(' ').length > 5)"
    )
    rows = [_text(page, f"#shadow-body tr[data-signal='{k}']") for k in ("wob", "inc", "depth")]
    assert "/ 15.0 N" in rows[0] and "/ 1.50 °" in rows[1] and "cm" in rows[2], rows
    assert "from commands" in _text(page, "#shadow-inputs").lower()  # the sim follows them
    assert not page.query_selector_all("#shadow-body tr.bad")  # a healthy run: no alarm
    assert not errors, errors
    page.close()
