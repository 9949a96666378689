"""Real headless Chromium for the browser tests: Debian's /usr/bin/chromium driven by Playwright
(never a downloaded browser). Tests using `needs_chromium` are marked `browser` and skip without it."""

from __future__ import annotations

import base64
import os
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("DRILLTWIN_ARTIFACTS", ROOT / "test-artifacts"))
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

needs_chromium = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason="needs Debian's chromium at /usr/bin/chromium (apt-get install chromium)",
    ),
]


def cdp_screenshot(ctx, page, path: Path) -> bytes:
    """PNG of the page through CDP (Playwright's own screenshot waits long for a quiet frame of
    a live WebGL page)."""
    cdp = ctx.new_cdp_session(page)
    png = base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
    cdp.detach()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png)
    return png


def open_page(ctx) -> tuple:
    """A new page of the context and the list its uncaught script errors collect in."""
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    return page, errors
