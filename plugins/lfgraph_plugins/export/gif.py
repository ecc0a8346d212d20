"""Kernel: animated GIFs — a refocus sweep and a circular walk over the views (a "wiggle").

Frames are linear images encoded as 8-bit sRGB (:func:`~.png.encode`) and written by Pillow
(looping, one palette per frame). The wiggle visits, for ``k = 0 … frames−1``, the view whose
offsets ``(u, v)`` are nearest to ``radius · (sin θ, cos θ)`` with ``θ = 2πk / frames``: real
views, no interpolation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfgraph_plugins.export.png import encode


def wiggle_path(u: np.ndarray, v: np.ndarray, *, frames: int, radius: float) -> list[tuple[int, int]]:
    """The ``(row, col)`` indices of the views a circular walk visits.

    Parameters
    ----------
    u, v : numpy.ndarray
        View offsets along each angular axis (the light field's coordinates).
    frames : int, keyword-only
        Points on the circle.
    radius : float, keyword-only
        Circle radius in view offsets.
    """
    if frames < 2:
        raise ValueError(f"a walk needs at least 2 frames, got {frames}")
    u, v = np.asarray(u, float), np.asarray(v, float)
    theta = 2 * np.pi * np.arange(frames) / frames
    return [(int(np.argmin(np.abs(u - radius * np.sin(t)))), int(np.argmin(np.abs(v - radius * np.cos(t)))))
            for t in theta]


def write_gif(path: Path, frames: list[np.ndarray], *, duration_ms: int = 100, exposure: float = 1.0) -> Path:
    """Write linear ``(y, x[, channel])`` frames as a looping animated GIF (sRGB-encoded)."""
    from PIL import Image

    if not frames:
        raise ValueError(f"{Path(path).name}: no frames")
    images = []
    for frame in frames:
        data = encode(frame, transfer="srgb", exposure=exposure, bit_depth=8)
        if data.ndim == 3 and data.shape[2] == 1:
            data = data[..., 0]
        images.append(Image.fromarray(np.ascontiguousarray(data)))
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(duration_ms), loop=0,
                   optimize=False)
    return Path(path)
