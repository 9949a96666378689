"""The browser tests' Chromium context (see tests/browser/chromium.py)."""

from __future__ import annotations

import tempfile

import pytest

from tests.browser.chromium import ARGS, CHROMIUM


@pytest.fixture(scope="module")
def browser_ctx():
    """One persistent Chromium context (fresh profile) per test module, 1920×1080 by default."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright (pip)")
    with sync_api.sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        ctx = p.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            headless=True,
            args=ARGS,
            viewport={"width": 1920, "height": 1080},
        )
        ctx.set_default_timeout(30_000)
        yield ctx
        ctx.close()
