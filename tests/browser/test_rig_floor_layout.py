"""The rig-floor page at the screens it must work on, and its controls, in real headless Chromium.

At 1280×800, 1920×1080, a 1024×768 tablet, 1280×720 and 4K: no horizontal overflow, the dial,
the alarms, the run state, the feed indicator and the toast inside the viewport, the whole
safety-alarm text shown (not cut by an ellipsis), the mode title clear of the clock, the target
rows above the footer. The bent-angle pick survives feed messages and is the angle fitted; a
refused action's reason is on the page, not only in a tooltip; the toast clears itself.
Screenshots go to test-artifacts/ (or $DRILLTWIN_ARTIFACTS)."""

from __future__ import annotations

import time

import httpx
import pytest

from server.app import Settings
from server.testing import LiveServer
from sim_core.config import load_scenario
from tests.browser.chromium import ARTIFACTS, ROOT, cdp_screenshot, needs_chromium, open_page

pytestmark = needs_chromium

SIZES = [(1280, 800), (1920, 1080), (1024, 768), (1280, 720), (3840, 2160)]

# Where the page's parts are, in CSS pixels of the viewport.
MEASURE = """() => {
  const box = (sel) => {
    const e = document.querySelector(sel);
    if (!e) return null;
    const b = e.getBoundingClientRect();
    return { left: b.left, top: b.top, right: b.right, bottom: b.bottom,
             scrollWidth: e.scrollWidth, clientWidth: e.clientWidth, text: e.textContent };
  };
  return {
    scrollWidth: document.documentElement.scrollWidth, innerWidth, innerHeight,
    dial: box('#dial'), alarms: box('#alarms'), safety: box('#alarms [data-code=safety]'),
    runState: box('#run-state'), feed: box('#feed-status'), toast: box('#toast'),
    mode: box('#mode'), clock: box('.clock'), targets: box('.targets-box'),
    footer: box('footer'),
  };
}"""


@pytest.fixture(scope="module")
def live():
    sc = load_scenario(ROOT / "scenarios" / "s3-competition-noisy.yaml")
    with LiveServer(Settings(scenario=sc, port=0, viser_port=None, speed=2.0)) as srv:
        yield srv


def _post(live, path: str, body: dict | None = None) -> httpx.Response:
    # actions take JSON only (an empty object for those without fields)
    return httpx.post(f"{live.url}/api/actions/{path}", json=body or {}, timeout=30)


def _state(live) -> dict:
    return httpx.get(f"{live.url}/api/state", timeout=10).json()


def _inside(b: dict, w: int, h: int) -> bool:
    return b["left"] >= 0 and b["top"] >= 0 and b["right"] <= w + 0.5 and b["bottom"] <= h + 0.5


def _seq(page) -> int:
    return page.evaluate("last ? last.seq : 0")


def test_bent_angle_pick_kept_across_feed_messages_and_fitted(browser_ctx, live):
    assert _post(live, "reset", {}).status_code == 200  # a fresh run, before kick-off (×2)
    page, errors = open_page(browser_ctx)
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(live.url + "/")
    page.wait_for_selector("#feed-status.on")
    st = _state(live)["status"]
    assert st["bent_angle_change_allowed"], st["bent_angle_reason"]
    assert 8.0 in st["bent_angles_available_deg"] and st["bent_angle_deg"] != 8.0

    page.select_option("#bent", "8")
    seq0 = _seq(page)
    page.wait_for_function(f"last && last.seq >= {seq0 + 10}", polling=100)  # 10 feed messages
    assert page.input_value("#bent") == "8"
    assert "picked 8°" in page.inner_text("#bent-reason")

    page.click("#btn-bent")
    page.wait_for_function("document.querySelector('#toast').textContent.includes('bent angle')")
    assert "bent angle 8°" in page.inner_text("#toast"), page.inner_text("#toast")
    assert _state(live)["status"]["bent_angle_deg"] == 8.0
    seq1 = _seq(page)
    page.wait_for_function(f"last && last.seq >= {seq1 + 5}", polling=100)
    assert page.input_value("#bent") == "8"  # the select now shows what is fitted
    assert page.inner_text("#bent-reason") == ""

    # the toast clears itself (5 s for a reply)
    t0 = time.monotonic()
    page.wait_for_function("document.querySelector('#toast').textContent === ''", timeout=10_000)
    assert 3.0 < time.monotonic() - t0 < 9.0
    assert not errors, errors
    page.close()


def test_layout_at_three_sizes_with_the_safety_alarm(browser_ctx, live):
    # a new run at ×5: vertical drilling lasts ~20 s and the safety sequence ~2 s of wall time
    assert _post(live, "speed", {"speed": 5}).status_code == 200
    assert _post(live, "reset", {}).status_code == 200
    page, errors = open_page(browser_ctx)
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(live.url + "/")
    page.wait_for_selector("#feed-status.on")

    # jam drilling on bottom, then pause while the safety sequence shows its alarm
    deadline = time.monotonic() + 60
    while _post(live, "jam").status_code != 200:  # retried until the bit drills on bottom
        assert time.monotonic() < deadline, _state(live)["mode"]
        time.sleep(0.1)
    deadline = time.monotonic() + 30
    while not any(a["code"] == "safety" for a in _state(live)["alarms"]):
        assert time.monotonic() < deadline, "no safety alarm after the jam"
        time.sleep(0.05)
    assert _post(live, "pause").status_code == 200
    try:
        message = next(a["message"] for a in _state(live)["alarms"] if a["code"] == "safety")
        page.wait_for_function("document.querySelector('#run-state').textContent === 'paused'")
        page.wait_for_selector("#alarms [data-code=safety]")
        page.evaluate("showToast('paused for the layout check: ' + 'x'.repeat(60), false)")
        # off bottom (picked up in the safety sequence) the TVD tile shows the bit, above the hole
        frame = _state(live)["frame"]
        assert page.text_content("#tvd-label") == "Bit depth TVD"
        assert page.text_content("#tvd") == f"{frame['est_bit_pos_i'][2]:.3f}"
        if not frame["on_bottom"]:
            assert frame["est_bit_pos_i"][2] < frame["est_pos_i"][2]
        for w, h in SIZES:
            page.set_viewport_size({"width": w, "height": h})
            page.wait_for_timeout(300)
            m = page.evaluate(MEASURE)
            cdp_screenshot(browser_ctx, page, ARTIFACTS / f"rig-floor-{w}x{h}.png")
            assert m["innerWidth"] == w
            assert m["scrollWidth"] <= w, f"{w}×{h}: page is {m['scrollWidth']} px wide"
            for part in ("dial", "alarms", "safety", "runState", "feed", "toast"):
                assert m[part] is not None and _inside(m[part], w, h), f"{w}×{h}: {part} {m[part]}"
            s = m["safety"]
            assert s["text"] == message
            assert s["scrollWidth"] <= s["clientWidth"], f"{w}×{h}: safety alarm clipped {s}"
            # the mode title does not run into the clock; the targets end above the footer
            mode, clock = m["mode"], m["clock"]
            assert mode["right"] <= clock["left"] or mode["bottom"] <= clock["top"], (mode, clock)
            assert m["targets"]["bottom"] <= m["footer"]["top"], (m["targets"], m["footer"])
    finally:
        assert _post(live, "resume").status_code == 200
    assert not errors, errors
    page.close()


def test_refused_action_reason_on_the_page(browser_ctx, live):
    assert _post(live, "speed", {"speed": 20}).status_code == 200  # to kick-off soon
    page = browser_ctx.new_page()
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(live.url + "/")
    page.wait_for_selector("#feed-status.on")
    # after kick-off the bent sub is locked: the reason is written next to the control
    page.wait_for_function(
        "last && last.recent_transitions.some((t) => t.to_mode === 'DIRECTIONAL_DRILLING')",
        timeout=60_000,
        polling=200,
    )
    page.wait_for_function("document.querySelector('#btn-bent').disabled")
    # drilling on bottom: the TVD tile is the bit's
    page.wait_for_function("last.frame.on_bottom", polling=100)
    assert page.text_content("#tvd-label") == "Bit depth TVD"
    reason = _state(live)["status"]["bent_angle_reason"]
    assert "after kick-off" in reason
    assert page.inner_text("#bent-reason") == f"bent sub locked: {reason}"
    # a click that races the lock (the button enabled a moment too long) is refused by the
    # server: the page shows why
    page.evaluate("const b = document.querySelector('#btn-bent'); b.disabled = false; b.click()")
    page.wait_for_function("document.querySelector('#toast').textContent.startsWith('refused')")
    toast = page.evaluate(MEASURE)["toast"]
    assert toast["text"] == f"refused: bent angle: {reason}"
    assert _inside(toast, 1280, 800) and toast["scrollWidth"] <= toast["clientWidth"]
    cdp_screenshot(browser_ctx, page, ARTIFACTS / "rig-floor-refused-1280x800.png")
    page.close()
