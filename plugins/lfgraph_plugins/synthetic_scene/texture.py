"""Kernel: band-limited procedural textures, exact at any continuous coordinate.

A texture is a finite sum of 2-D sinusoids ``Σ_k a_k·sin(2π(f_y,k·y + f_x,k·x) + φ_k)`` whose
frequencies stay well below the Nyquist limit (≤ 0.3 cycles per pixel). Sampling it on a shifted
grid is therefore *exact* (no interpolation), which is what makes a rendered view an exact
sub-pixel translate of the layer. ``Σ|a_k| = 1``, so values stay within [−1, 1].

Evaluation on a separable grid ``(y_i, x_j)`` uses ``sin(A + B) = sin A cos B + cos A sin B``: two
small matrix products instead of ``K·ny·nx`` sines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("noise", "checker", "flat")
#: Highest frequency any texture may use (cycles per pixel); Nyquist is 0.5.
MAX_FREQUENCY = 0.3
N_SINES = 24


@dataclass(frozen=True)
class Texture:
    """Sinusoid terms of a texture (arrays of equal length; frequencies in cycles per pixel)."""

    fy: np.ndarray
    fx: np.ndarray
    phase: np.ndarray
    amplitude: np.ndarray

    def __len__(self) -> int:
        return int(self.fy.size)


def make_texture(kind: str, *, scale: float, rng: np.random.Generator) -> Texture:
    """Draw a band-limited texture.

    Parameters
    ----------
    kind : {"noise", "checker", "flat"}
        ``noise``: 24 sinusoids of random orientation, phase and frequency in
        ``[0.6, 1.4] / scale``; ``checker``: the smooth checkerboard
        ``sin(2πy/scale)·sin(2πx/scale)`` at a random phase; ``flat``: no texture.
    scale : float, keyword-only
        Characteristic period in pixels (``noise``: centre wavelength; ``checker``: period).
    rng : numpy.random.Generator, keyword-only
        Source of the random terms.

    Returns
    -------
    Texture

    Raises
    ------
    ValueError
        For an unknown kind, or a scale whose frequencies would exceed :data:`MAX_FREQUENCY`.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown texture kind {kind!r} (choose from {', '.join(KINDS)})")
    if kind == "flat":
        empty = np.zeros(0)
        return Texture(empty, empty, empty, empty)
    highest = 1.4 / scale if kind == "noise" else np.sqrt(2.0) / scale
    if not np.isfinite(scale) or highest > MAX_FREQUENCY:
        raise ValueError(
            f"texture scale {scale} px is too fine for a band-limited {kind} texture "
            f"(its highest frequency {highest:.3f} exceeds {MAX_FREQUENCY} cycles/px; use scale ≥ "
            f"{(1.4 if kind == 'noise' else np.sqrt(2.0)) / MAX_FREQUENCY:.1f})"
        )
    if kind == "checker":
        py, px = rng.uniform(0.0, 2 * np.pi, size=2)
        f = 1.0 / scale
        # sin(a)·sin(b) = ½ sin(a − b + π/2) − ½ sin(a + b + π/2)
        return Texture(
            fy=np.array([f, f]),
            fx=np.array([-f, f]),
            phase=np.array([py - px + np.pi / 2, py + px + np.pi / 2]),
            amplitude=np.array([0.5, -0.5]),
        )
    theta = rng.uniform(0.0, np.pi, size=N_SINES)
    freq = rng.uniform(0.6, 1.4, size=N_SINES) / scale
    phase = rng.uniform(0.0, 2 * np.pi, size=N_SINES)
    amplitude = rng.uniform(0.5, 1.0, size=N_SINES)
    amplitude /= amplitude.sum()
    return Texture(freq * np.sin(theta), freq * np.cos(theta), phase, amplitude)


def evaluate(texture: Texture, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Evaluate ``texture`` on the grid ``y[:, None] × x[None, :]`` of continuous coordinates.

    Parameters
    ----------
    texture : Texture
    y, x : numpy.ndarray
        1-D row and column coordinates (pixels, any real values).

    Returns
    -------
    numpy.ndarray
        float64 ``(len(y), len(x))`` in [−1, 1].
    """
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if len(texture) == 0:
        return np.zeros((y.size, x.size))
    a = 2 * np.pi * np.outer(y, texture.fy) + texture.phase  # (ny, K)
    b = 2 * np.pi * np.outer(x, texture.fx)  # (nx, K)
    amp = texture.amplitude
    return np.sin(a) @ (amp * np.cos(b)).T + np.cos(a) @ (amp * np.sin(b)).T
