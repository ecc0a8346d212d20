"""Truth from outside the code under test: independent formulas the tests compare against.

Nothing here imports lfgraph's kernels: a PFM parser of its own, and the parallax of a light
field measured by phase correlation straight from the definition of α in the README ("a point
at ``p`` in the centre view is at ``p + d·(u, v)`` in view ``(u, v)``; it is sharp at α = d").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_pfm_rows_top_down(path: Path) -> np.ndarray:
    """A PFM image (PF/Pf), rows top → bottom (the format stores them bottom → top)."""
    data = Path(path).read_bytes()
    parts, pos = [], 0
    while len(parts) < 4:  # "Pf", width, height, scale, each followed by whitespace
        while data[pos:pos + 1].isspace():
            pos += 1
        start = pos
        while not data[pos:pos + 1].isspace():
            pos += 1
        parts.append(data[start:pos].decode("ascii"))
    pos += 1
    kind, width, height, scale = parts[0], int(parts[1]), int(parts[2]), float(parts[3])
    channels = 3 if kind == "PF" else 1
    dtype = "<f4" if scale < 0 else ">f4"
    img = np.frombuffer(data, dtype=dtype, count=width * height * channels, offset=pos)
    img = img.reshape(height, width, channels) if channels == 3 else img.reshape(height, width)
    return np.flipud(img).astype(np.float64)


def phase_shift(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """``(dy, dx)`` such that ``b(p) ≈ a(p − (dy, dx))`` (b is a moved by (dy, dx)); sub-pixel.

    Normalised cross-power spectrum of Hann-windowed, mean-removed images; the peak is refined
    by a parabola through its neighbours along each axis.
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    win = np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))
    fa = np.fft.fft2((a - a.mean()) * win)
    fb = np.fft.fft2((b - b.mean()) * win)
    cross = fb * np.conj(fa)
    corr = np.fft.ifft2(cross / np.maximum(np.abs(cross), 1e-12)).real
    iy, ix = np.unravel_index(np.argmax(corr), corr.shape)

    def refine(c_m, c_0, c_p):
        den = c_m - 2 * c_0 + c_p
        return 0.0 if den >= 0 else 0.5 * (c_m - c_p) / den

    ny, nx = corr.shape
    dy = iy + refine(corr[(iy - 1) % ny, ix], corr[iy, ix], corr[(iy + 1) % ny, ix])
    dx = ix + refine(corr[iy, (ix - 1) % nx], corr[iy, ix], corr[iy, (ix + 1) % nx])
    dy = dy - ny if dy > ny / 2 else dy
    dx = dx - nx if dx > nx / 2 else dx
    return float(dy), float(dx)


def luma(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img, np.float64)
    return img.mean(axis=-1) if img.ndim == 3 else img


def measured_disparity(lf: np.ndarray, u: np.ndarray, v: np.ndarray, roi, *, margin: int = 0) -> float:
    """Parallax per unit view offset inside ``roi = [y0, y1, x0, x1]``, by phase correlation.

    Compares the two outermost views along ``v`` (same ``u``, the middle row) and along ``u``
    (the middle column) and returns the mean of the two disparities: by the README's
    definition, view ``(u, v)`` shows the point at ``p + d·(u, v)``.
    """
    y0, y1, x0, x1 = (int(c) for c in roi)
    mu, mv = len(u) // 2, len(v) // 2
    crop = (slice(y0 + margin, y1 - margin), slice(x0 + margin, x1 - margin))
    _, dx = phase_shift(luma(lf[mu, 0][crop]), luma(lf[mu, -1][crop]))
    dy, _ = phase_shift(luma(lf[0, mv][crop]), luma(lf[-1, mv][crop]))
    return float(np.mean([dx / (v[-1] - v[0]), dy / (u[-1] - u[0])]))


def smooth_texture(shape, seed: int = 0) -> np.ndarray:
    """A seeded random texture, Gaussian-blurred (σ 1.2 px) and stretched to [0, 1]."""
    import scipy.ndimage as ndi

    tex = ndi.gaussian_filter(np.random.default_rng(seed).random(shape), 1.2)
    return (tex - tex.min()) / np.ptp(tex)


def shifted_copies(tex: np.ndarray, d: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lf, offsets)``: ``n × n`` views, view ``(u, v)`` = ``tex`` displaced by ``d·(u, v)`` (cubic
    shift), so the light field is sharp at α = d by definition; offsets ``-(n−1)/2 … (n−1)/2``."""
    import scipy.ndimage as ndi

    off = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    lf = np.empty((n, n) + tex.shape + (1,), np.float32)
    for i, du in enumerate(off):
        for j, dv in enumerate(off):
            lf[i, j, :, :, 0] = ndi.shift(tex, (d * du, d * dv), order=3, mode="nearest")
    return lf, off
