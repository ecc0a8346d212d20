"""What a viewer page shows, read from the browser: its on-screen geometry, screenshots mapped to
scene pixels, the WebXR emulator and its framebuffer. Shared by the viewer and wide-scene tests;
every mapping here uses the page's element boxes (``getBoundingClientRect``) or the emulated
headset's own parameters, never the page's pan or scale state."""

from __future__ import annotations

import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

IWER_ENV = "LFGRAPH_IWER"
IWER_DEFAULT = Path.home() / ".cache" / "lfgraph-npm" / "node_modules" / "iwer" / "build" / "iwer.js"


def boxes(page) -> dict:
    """CSS boxes of the canvas (the whole scaled scene) and of the stage that clips it."""
    return page.page.evaluate("""() => {
        const c = document.getElementById('view').getBoundingClientRect();
        const s = document.getElementById('stage').getBoundingClientRect();
        return {canvas: [c.left, c.top, c.width, c.height], stage: [s.left, s.top, s.width, s.height],
                dpr: window.devicePixelRatio};
    }""")


def client_point(page, x: float, y: float, size) -> tuple[float, float]:
    """Client (CSS) position of scene point ``(x, y)`` (scene ``size = (h, w)``) via the canvas's box."""
    left, top, width, height = boxes(page)["canvas"]
    return left + x * width / size[1], top + y * height / size[0]


def click_scene_pixel(page, x: int, y: int, size) -> None:
    """Click the centre of scene pixel ``(x, y)``; it must be inside the visible stage."""
    cx, cy = client_point(page, x + 0.5, y + 0.5, size)
    sl, st, sw, sh = boxes(page)["stage"]
    assert sl <= cx < sl + sw and st <= cy < st + sh, f"scene pixel {(x, y)} is not on screen"
    page.page.mouse.click(cx, cy)


def visible_scene(page, size):
    """Screenshot of the stage (device pixels) and the scene pixel each device pixel shows."""
    b = boxes(page)
    png = page.page.locator("#stage").screenshot(type="png")
    shot = cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    sl, st, _, _ = b["stage"]
    cl, ct, cw, ch = b["canvas"]
    dpr = b["dpr"]
    iy, ix = np.mgrid[0 : shot.shape[0], 0 : shot.shape[1]]
    sx = (sl + (ix + 0.5) / dpr - cl) * size[1] / cw  # scene coordinates of each device pixel's centre
    sy = (st + (iy + 0.5) / dpr - ct) * size[0] / ch
    # away from scene-pixel borders, where rounding of the backing store may pick either neighbour
    inside = ((sx >= 0) & (sx < size[1]) & (sy >= 0) & (sy < size[0])
              & (np.abs(sx - np.round(sx)) > 0.1) & (np.abs(sy - np.round(sy)) > 0.1))
    return shot, np.floor(sx).astype(int), np.floor(sy).astype(int), inside


def level_errors(page, levels, size, rect=None) -> np.ndarray:
    """Mean |displayed − level| over the visible scene (or its part in ``rect`` = ``[y0, y1, x0, x1]``)
    for each candidate level image ``(y, x, 3)`` uint8."""
    shot, xs, ys, inside = visible_scene(page, size)
    if rect is not None:
        y0, y1, x0, x1 = rect
        inside &= (ys >= y0) & (ys < y1) & (xs >= x0) & (xs < x1)
    assert inside.sum() > 1000, "too little of the scene on screen to tell the depth images apart"
    xi, yi = xs[inside], ys[inside]
    got = shot[inside].astype(np.float64)
    return np.array([np.abs(got - lv[yi, xi].astype(np.float64)).mean() for lv in levels])


def display(img: np.ndarray) -> np.ndarray:
    from lfgraph_plugins.export.png import encode

    out = encode(np.asarray(img, np.float32))
    return np.repeat(out[..., None], 3, -1) if out.ndim == 2 else out[..., :3]


def iwer_bundle() -> Path:
    path = Path(os.environ.get(IWER_ENV, IWER_DEFAULT))
    if not path.exists():
        msg = f"iwer WebXR emulator not found at {path} (npm install iwer; set {IWER_ENV})"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return path


def quat_from_minus_z(d):
    """Unit quaternion (x, y, z, w) turning the −z axis onto direction ``d`` (independent formula)."""
    a = np.array([0.0, 0.0, -1.0])
    d = np.asarray(d, float) / np.linalg.norm(d)
    axis = np.cross(a, d)
    s = np.linalg.norm(axis)
    angle = math.atan2(s, float(a @ d))
    axis = axis / s if s > 1e-12 else np.array([0.0, 1.0, 0.0])
    return [*(axis * math.sin(angle / 2)), math.cos(angle / 2)]


XR_FOVY = math.radians(40)  # the emulated headset's vertical FOV: the scene spans many framebuffer pixels
XR_DEVICE = ("window.__xrdevice = new IWER.XRDevice(IWER.metaQuest3, {stereoEnabled: false, visibilityMask: null,"
             f" fovy: {XR_FOVY}}}); window.__xrdevice.installRuntime({{forceInstall: true}});")


def xr_framebuffer(page) -> np.ndarray:
    """The emulated headset's framebuffer as presented (the XR layer's canvas), ``(h, w, 3)`` RGB."""
    canvas = page.page.locator("[data-webxr_runtime] canvas").first
    png = canvas.screenshot(type="png")
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def xr_scene_coordinates(shape, *, eye_x, fovy, f, cx, cy, radius):
    """Pinhole-scene pixel (index coordinates) seen by each framebuffer pixel of a mono view.

    Independent of the page: the eye, ``eye_x`` to the right of the head (the left eye's
    −ipd/2: a mono view shows it), looks along −z (identity orientation) with a perspective of
    vertical FOV ``fovy`` over the framebuffer; each pixel's ray meets the cylinder of
    ``radius`` about the head's vertical axis at azimuth θ, height Y; the pinhole scene has
    column ``cx + f·tan θ`` and row ``cy − Y·f / (R·cos θ)`` there.
    """
    h, w = shape
    iy, ix = np.mgrid[0:h, 0:w].astype(np.float64)
    t = math.tan(fovy / 2)
    dx, dy, dz = (2 * (ix + 0.5) / w - 1) * t * w / h, (1 - 2 * (iy + 0.5) / h) * t, -np.ones_like(ix)
    a, b, c = dx**2 + dz**2, 2 * eye_x * dx, eye_x**2 - radius**2  # |(eye_x, 0) + s·(dx, dz)| = R
    s = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    px, height, pz = eye_x + s * dx, s * dy, s * dz
    theta = np.arctan2(px, -pz)
    return cx + f * np.tan(theta), cy - height * f / (radius * np.cos(theta))
