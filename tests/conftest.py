"""Shared fixtures. Real data come through lfgraph.testing.shared_data (skips when absent), from
``../shared/data`` beside the repository unless ``LFGRAPH_SHARED_DATA`` names another folder."""

import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
# this repository's layout (subprocesses the tests start inherit it)
os.environ.setdefault("LFGRAPH_SHARED_DATA", str(Path(__file__).resolve().parents[1].parent / "shared" / "data"))

import pytest


@pytest.fixture(scope="session")
def chromium():
    """Debian's headless Chromium under Playwright (see ``tests/browser.py``), one per session.

    Skipped where Chromium or Playwright is missing, except under CI (``CI`` set), where
    ``.ci/run`` installs both and their absence is a failure.
    """
    import browser

    missing = None
    if not browser.CHROMIUM.exists():
        missing = f"{browser.CHROMIUM} not installed (apt-get install chromium)"
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing = missing or "playwright not installed (pip install -e '.[test]')"
    if missing:
        if os.environ.get("CI"):
            pytest.fail(missing)
        pytest.skip(missing)
    with sync_playwright() as pw:
        b = browser.launch(pw)
        try:
            yield b
        finally:
            b.close()
