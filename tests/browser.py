"""Real headless Chromium for the tests of offline web pages (the HTML report, the VR viewer).

Debian's ``/usr/bin/chromium`` driven by Playwright for Python (never Playwright's own browser
download); ``.ci/run`` installs the package. Use the ``chromium`` fixture of ``tests/conftest.py``
and :func:`open_offline`::

    def test_page(chromium, tmp_path):
        page = open_offline(chromium, tmp_path / "index.html")
        assert page.problems() == []
        assert not is_blank(page.screenshot())

A page is loaded from disk with every request that is not ``file:``/``data:``/``blob:`` recorded
and aborted, so "no remote URL" is observed, not assumed; console errors, uncaught exceptions
and failed requests are collected too.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
]
LOCAL_SCHEMES = ("file:", "data:", "blob:", "about:")

# every <img> (and SVG <image>) must have decoded to a non-empty bitmap
_BROKEN_IMAGES_JS = """() => Array.from(document.images)
    .filter(im => !(im.complete && im.naturalWidth > 0 && im.naturalHeight > 0))
    .map(im => im.getAttribute('src').slice(0, 120))"""


def launch(playwright):
    """Launch Debian's Chromium headless with the offline flags (no network, no updates)."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)


@dataclass
class OfflinePage:
    """A page opened from disk, with what it did while loading."""

    page: object
    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    remote_requests: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)

    def broken_images(self) -> list[str]:
        """``src`` of every ``<img>`` that did not decode (truncated to 120 characters)."""
        return self.page.evaluate(_BROKEN_IMAGES_JS)

    def image_count(self) -> int:
        return int(self.page.evaluate("() => document.images.length"))

    def problems(self) -> list[str]:
        """Console errors, uncaught exceptions, remote or failed requests and broken images."""
        return ([f"console error: {m}" for m in self.console_errors]
                + [f"page error: {m}" for m in self.page_errors]
                + [f"remote request: {u}" for u in self.remote_requests]
                + [f"failed request: {u}" for u in self.failed_requests]
                + [f"image did not decode: {s}" for s in self.broken_images()])

    def screenshot(self, *, full_page: bool = True) -> np.ndarray:
        """The rendered page as an ``(h, w, 3)`` uint8 RGB array."""
        import cv2

        png = self.page.screenshot(full_page=full_page, type="png")
        bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        return bgr[..., ::-1]


def open_offline(browser, path: str | os.PathLike, *, width: int = 1280, height: int = 900,
                 timeout_ms: int = 60_000, device_scale_factor: float = 1.0) -> OfflinePage:
    """Open ``path`` (an HTML file) in a fresh context, blocking and recording remote requests.

    ``width`` × ``height`` is the viewport in CSS pixels, ``device_scale_factor`` the page's
    ``devicePixelRatio`` (screenshots are in device pixels).
    """
    context = browser.new_context(viewport={"width": width, "height": height}, offline=True,
                                  device_scale_factor=device_scale_factor)
    page = context.new_page()
    out = OfflinePage(page)
    page.on("console", lambda msg: out.console_errors.append(msg.text) if msg.type == "error" else None)
    page.on("pageerror", lambda exc: out.page_errors.append(str(exc)))
    page.on("requestfailed", lambda req: None if req.url in out.remote_requests
            else out.failed_requests.append(f"{req.url[:120]} ({req.failure})"))

    def route(r):
        url = r.request.url
        if url.startswith(LOCAL_SCHEMES):
            r.continue_()
        else:
            out.remote_requests.append(url)
            r.abort()

    page.route("**/*", route)
    page.goto(Path(path).resolve().as_uri(), wait_until="load", timeout=timeout_ms)
    page.wait_for_load_state("networkidle", timeout=timeout_ms)
    return out


def is_blank(rgb: np.ndarray, *, min_std: float = 4.0, min_colours: int = 16) -> bool:
    """True when a screenshot is (nearly) one flat colour: tiny spread or hardly any colours."""
    flat = rgb.reshape(-1, rgb.shape[-1])
    colours = len(np.unique(flat[:: max(1, len(flat) // 200_000)], axis=0))
    return float(flat.std()) < min_std or colours < min_colours
