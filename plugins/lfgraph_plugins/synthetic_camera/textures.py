"""Kernel: deterministic band-limited textures on scene planes, and their bilinear sampling.

A texture is an RGB raster ``(3, H, W)`` of linear reflectance in [0, 1] laid on the plane with
its top-left corner at scene ``(x0, y0)`` and ``texel`` metres per texel (4 texels per feature).
Every pattern is low-passed by a Gaussian of about a quarter feature, so sampling at the
decoded-view pixel pitch (a third of a feature by default) is free of aliasing and the
point-sampled ideal light field is an exact ground truth. Kinds:

* ``noise`` — Gaussian-filtered white noise (blobs of about one feature), a second field tints
  the colour;
* ``text`` — rows of random 3×5-stroke glyphs grouped in words, dark ink on the colour (the
  labels of the paper's objects);
* ``checker`` — squares of one feature; ``dot`` — one bright disc of radius ``feature`` on
  black, centred (for parallax measurements); ``uniform`` — the colour;
* ``checkerboard`` — a calibration target: ``squares = (cols, rows)`` squares of ``feature``
  (the top-left one dark) centred on the object, a white border around them; 16 texels per
  square and the square edges on texel boundaries (for the default sizes), so the inner corners
  lie exactly at ``centre + ((i − cols/2)·sq, (j − rows/2)·sq)``, ``i = 1 … cols − 1``;
* ``edge`` — a black/white step edge: the left half dark, the right half the colour, the step
  at the object's centre (the paper's Fig. 12 target).

The random draws use ``numpy.random.default_rng([seed, kind])``, so a texture depends only on
its spec and size.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from lfgraph_plugins.synthetic_camera.params import TextureSpec

TEXELS_PER_FEATURE = 4
TEXELS_PER_SQUARE = 16  # checkerboard targets: sharp, exactly placed square edges
MAX_TEXELS = 4096


@dataclass(frozen=True)
class Texture:
    """An RGB raster on a plane (see the module docstring)."""

    data: np.ndarray  # (3, H, W) float32
    x0: float
    y0: float
    texel: float

    def sample(self, xw: np.ndarray, yw: np.ndarray, channel: np.ndarray | int | None = None) -> np.ndarray:
        """Bilinear samples at scene points (edge texels repeat outside the raster).

        Parameters
        ----------
        xw, yw : numpy.ndarray
            Scene coordinates (m), same shape.
        channel : int or numpy.ndarray, optional
            Channel index (0 R, 1 G, 2 B) per point; ``None`` returns all three.

        Returns
        -------
        numpy.ndarray
            float32 samples of ``xw``'s shape, or ``(..., 3)`` when ``channel`` is ``None``.
        """
        _, h, w = self.data.shape
        fx = (np.asarray(xw, np.float32) - np.float32(self.x0)) / np.float32(self.texel) - np.float32(0.5)
        fy = (np.asarray(yw, np.float32) - np.float32(self.y0)) / np.float32(self.texel) - np.float32(0.5)
        np.clip(fx, 0, w - 1, out=fx)
        np.clip(fy, 0, h - 1, out=fy)
        ix = np.minimum(fx.astype(np.int32), w - 2) if w > 1 else np.zeros(fx.shape, np.int32)
        iy = np.minimum(fy.astype(np.int32), h - 2) if h > 1 else np.zeros(fy.shape, np.int32)
        ax, ay = fx - ix, fy - iy
        flat = self.data.reshape(-1)
        base = iy * w + ix
        dx, dy = (1 if w > 1 else 0), (w if h > 1 else 0)

        def one(b):
            top = flat[b] * (1 - ax) + flat[b + dx] * ax
            bot = flat[b + dy] * (1 - ax) + flat[b + dy + dx] * ax
            return top * (1 - ay) + bot * ay

        if channel is None:
            return np.stack([one(base + c * h * w) for c in range(3)], axis=-1)
        return one(base + np.asarray(channel, np.int32) * (h * w))


def make_texture(spec: TextureSpec, *, width_m: float, height_m: float, feature_m: float,
                 x0: float, y0: float) -> Texture:
    """Build the raster of ``spec`` covering ``width_m × height_m`` from scene ``(x0, y0)``.

    ``feature_m`` is the resolved feature size (the spec's or the camera-derived default).
    """
    if not (feature_m > 0 and width_m > 0 and height_m > 0):
        raise ValueError(f"texture needs a positive size and feature, got {width_m}×{height_m} m, "
                         f"feature {feature_m} m")
    texel = feature_m / (TEXELS_PER_SQUARE if spec.kind == "checkerboard" else TEXELS_PER_FEATURE)
    texel = max(texel, max(width_m, height_m) / MAX_TEXELS)
    w = max(2, int(math.ceil(width_m / texel)))
    h = max(2, int(math.ceil(height_m / texel)))
    k = feature_m / texel  # texels per feature (≤ 4 when capped)
    rng = np.random.default_rng([int(spec.seed), zlib.crc32(spec.kind.encode())])
    colour = np.asarray(spec.colour, np.float32)[:, None, None]
    c = float(spec.contrast)
    if spec.kind == "uniform":
        data = np.broadcast_to(colour, (3, h, w)).copy()
    elif spec.kind == "noise":
        lum = _noise(rng, h, w, sigma=k / 2.5)
        tint = _noise(rng, h, w, sigma=2 * k)[None] * 0.15
        data = colour * (1 - c / 2 + c / 2 * lum[None]) * (1 + tint * np.array([1, -0.5, -1], np.float32)[:, None, None])
    elif spec.kind == "text":
        ink = _text(rng, h, w, stroke=k)
        data = colour * (1 - c * ink[None])
    elif spec.kind == "checker":
        yy, xx = np.mgrid[0:h, 0:w]
        sq = (((xx + 0.5) // k + (yy + 0.5) // k) % 2).astype(np.float32)
        sq = ndimage.gaussian_filter(sq, sigma=k / 4, mode="nearest")
        data = colour * (1 - c + c * sq[None])
    elif spec.kind == "checkerboard":
        dark = _checkerboard(h, w, texel=texel, square=feature_m, squares=spec.squares, width_m=width_m,
                             height_m=height_m)
        data = colour * (1 - c * dark[None])
    elif spec.kind == "edge":
        xx = (np.arange(w) + 0.5) * texel
        dark = np.broadcast_to((xx < width_m / 2).astype(np.float32), (h, w))
        dark = ndimage.gaussian_filter(dark, sigma=0.5, mode="nearest")
        data = colour * (1 - c * dark[None])
    elif spec.kind == "dot":
        yy, xx = np.mgrid[0:h, 0:w]
        r = np.hypot(xx + 0.5 - w / 2, yy + 0.5 - h / 2)
        disc = np.clip(k - r + 0.5, 0, 1).astype(np.float32)  # radius = one feature
        disc = ndimage.gaussian_filter(disc, sigma=k / 4, mode="constant")
        data = colour * disc[None]
    else:  # pragma: no cover - the params model restricts the kinds
        raise ValueError(f"unknown texture kind {spec.kind!r}")
    data = np.clip(data, 0, 1).astype(np.float32)
    return Texture(data=np.ascontiguousarray(data), x0=float(x0), y0=float(y0), texel=float(texel))


def _noise(rng: np.random.Generator, h: int, w: int, *, sigma: float) -> np.ndarray:
    """Band-limited noise in [0, 1] (Gaussian-filtered white noise, ≈ ±2.5 σ mapped to 0…1)."""
    field = ndimage.gaussian_filter(rng.standard_normal((h, w)).astype(np.float32), sigma=max(sigma, 0.5),
                                    mode="wrap")
    std = float(field.std()) or 1.0
    return np.clip(0.5 + field / (5 * std), 0, 1)


def _text(rng: np.random.Generator, h: int, w: int, *, stroke: float) -> np.ndarray:
    """Ink coverage in [0, 1]: lines of words of random 3×5 glyphs, strokes ``stroke`` texels wide."""
    stroke = min(stroke, h / 8)  # at least one line of text fits
    cols, rows = max(1, int(w / stroke)), max(1, int(h / stroke))
    grid = np.zeros((rows, cols), np.float32)
    y = 1
    while y + 5 <= rows - 1:
        x = 1 + int(rng.integers(0, 3))
        while x + 3 <= cols - 1:
            for _ in range(int(rng.integers(2, 7))):  # one word
                if x + 3 > cols - 1:
                    break
                glyph = rng.random((5, 3)) < 0.5
                glyph[rng.integers(0, 5), :] = True  # every glyph has a bar
                grid[y:y + 5, x:x + 3] = glyph
                x += 4
            x += 3  # word space
        y += 7  # line spacing
    yy = ((np.arange(h) + 0.5) / stroke).astype(int).clip(0, rows - 1)
    xx = ((np.arange(w) + 0.5) / stroke).astype(int).clip(0, cols - 1)
    ink = grid[yy[:, None], xx[None, :]]
    return np.clip(ndimage.gaussian_filter(ink, sigma=stroke / 4, mode="constant"), 0, 1)


def _checkerboard(h: int, w: int, *, texel: float, square: float, squares: tuple[int, int], width_m: float,
                  height_m: float) -> np.ndarray:
    """Dark coverage in [0, 1] of a ``cols × rows`` checkerboard centred on a ``width_m × height_m`` raster."""
    cols, rows = squares
    u = (np.arange(w) + 0.5) * texel / square - (width_m / square - cols) / 2  # in squares from the board's corner
    v = (np.arange(h) + 0.5) * texel / square - (height_m / square - rows) / 2
    iu, iv = np.floor(u).astype(int), np.floor(v).astype(int)
    inside = ((iu >= 0) & (iu < cols))[None, :] & ((iv >= 0) & (iv < rows))[:, None]
    dark = inside & (((iu[None, :] + iv[:, None]) % 2) == 0)
    return ndimage.gaussian_filter(dark.astype(np.float32), sigma=0.5, mode="nearest")
