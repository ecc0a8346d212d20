"""The browser fixture sees what it claims to: remote requests, console errors, broken images."""

import base64

from browser import is_blank, open_offline

import numpy as np

# a 2×2 PNG (red, green / blue, white)
PNG = base64.b64encode(bytes.fromhex(
    "89504e470d0a1a0a0000000d4948445200000002000000020802000000fdd49a730000001249444154789c"
    "63f8cfc0c000c20cff8100001fee05fb0bd9688b0000000049454e44ae426082")).decode()


def test_offline_page_reports_remote_urls_console_errors_and_broken_images(chromium, tmp_path):
    (tmp_path / "local.png").write_bytes(base64.b64decode(PNG))
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    page_file = tmp_path / "index.html"
    page_file.write_text(
        "<!doctype html><html><body><h1>check</h1>"
        f'<img src="data:image/png;base64,{PNG}" width="64"><img src="local.png" width="64">'
        '<img src="broken.png"><img src="https://cdn.example.invalid/x.png">'
        '<script>console.error("deliberate")</script></body></html>')
    page = open_offline(chromium, page_file)
    assert page.remote_requests == ["https://cdn.example.invalid/x.png"]
    assert page.console_errors and "deliberate" in page.console_errors[0]
    assert sorted(page.broken_images()) == ["broken.png", "https://cdn.example.invalid/x.png"]
    assert page.image_count() == 4


def test_a_clean_page_has_no_problems_and_blank_detection(chromium, tmp_path):
    page_file = tmp_path / "index.html"
    page_file.write_text("<!doctype html><html><body style='margin:0;background:#fff'></body></html>")
    page = open_offline(chromium, page_file, width=320, height=200)
    assert page.problems() == []
    assert is_blank(page.screenshot())
    noise = np.random.default_rng(0).integers(0, 256, (50, 60, 3), dtype=np.uint8)
    assert not is_blank(noise)
