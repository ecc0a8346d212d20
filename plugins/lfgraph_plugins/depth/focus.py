"""Kernel: the depth-from-focus cue of a focal stack (windowed Tenengrad per α).

The paper's sharpness measure is Tenengrad (eq. 12), the squared Sobel gradient magnitude.
Per pixel and α it is averaged over a small window of the refocused luma: the *focus volume*
``F(α, y, x)``. A pixel is sharpest at the α where its scene point lies on the refocus plane.
:func:`tenengrad_argmax_depth` is the plain per-pixel depth from focus (argmax of ``F`` with a
parabola through the three values around it) that benchmarks compare against.
"""

from __future__ import annotations

import cv2
import numpy as np

LUMA_WEIGHTS = np.array([0.299, 0.587, 0.114], np.float32)


def luma(image: np.ndarray) -> np.ndarray:
    """Return the Rec. 601 luma of ``(..., channel)`` data (one channel is returned as is)."""
    image = np.asarray(image, dtype=np.float32)
    if image.shape[-1] == 1:
        return image[..., 0]
    if image.shape[-1] != 3:
        raise ValueError(f"expected 1 or 3 channels, got {image.shape[-1]}")
    return image @ LUMA_WEIGHTS


def focus_volume(stack: np.ndarray, *, window: int = 7) -> np.ndarray:
    """Return the windowed Tenengrad ``(alpha, y, x)`` of a focal stack.

    Parameters
    ----------
    stack : numpy.ndarray
        ``(alpha, y, x, channel)`` focal stack.
    window : int, keyword-only
        Side of the (box) averaging window, odd.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be a positive odd number, got {window}")
    gray = luma(stack)
    out = np.empty(gray.shape, np.float32)
    for i, img in enumerate(gray):
        gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
        gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
        out[i] = cv2.boxFilter(gx * gx + gy * gy, -1, (window, window), borderType=cv2.BORDER_REPLICATE)
    return out


def subsample_extremum(
    volume: np.ndarray, alphas: np.ndarray, *, minimum: bool, points: int = 3, index: np.ndarray | None = None
) -> np.ndarray:
    """Per pixel the α of the volume's arg-extremum refined by a parabola through 3 samples.

    With ``points=5`` the parabola is the least-squares fit to the 5 samples around the
    extremum (3 where it lies next to the end of the grid): less biased towards the grid than
    the 3-point interpolation on smooth, aggregated cost curves.

    Parameters
    ----------
    volume : numpy.ndarray
        ``(alpha, y, x)`` scores.
    alphas : numpy.ndarray
        The α grid, ascending in equal steps.
    minimum : bool, keyword-only
        Find the minimum (a cost) rather than the maximum (a focus measure).
    points : int, keyword-only
        3 (interpolating parabola) or 5 (least-squares parabola).
    index : numpy.ndarray, optional, keyword-only
        ``(y, x)`` grid index of the extremum to refine (default: the arg-extremum).

    Returns
    -------
    numpy.ndarray
        ``(y, x)`` float32 α; the parabola's vertex is kept within half a step of the sample.
    """
    alphas = np.asarray(alphas, dtype=np.float64)
    na = alphas.size
    if na < 3:
        raise ValueError(f"need at least 3 α values, got {na}")
    step = np.diff(alphas)
    if not np.allclose(step, step[0], rtol=1e-6, atol=1e-9) or step[0] <= 0:
        raise ValueError("the α grid must be ascending in equal steps")
    vol = volume if minimum else -volume
    idx = np.argmin(vol, axis=0) if index is None else np.asarray(index)
    mid = np.clip(idx, 1, na - 2)
    cm = np.take_along_axis(vol, (mid - 1)[None], 0)[0]
    c0 = np.take_along_axis(vol, mid[None], 0)[0]
    cp = np.take_along_axis(vol, (mid + 1)[None], 0)[0]
    den = cm - 2 * c0 + cp
    off = np.where(den > 0, 0.5 * (cm - cp) / np.where(den > 0, den, 1), 0.0)
    if points == 5 and na >= 5:
        # least squares over offsets −2…2 in the orthogonal basis {1, k, k² − 2}: vertex −b / 2c
        mid5 = np.clip(idx, 2, na - 3)
        k = np.arange(-2, 3)
        ck = [np.take_along_axis(vol, (mid5 + j)[None], 0)[0] for j in k]
        b = sum(j * c for j, c in zip(k, ck)) / 10.0
        c2 = sum((j * j - 2) * c for j, c in zip(k, ck)) / 14.0
        off5 = np.where(c2 > 0, -b / (2 * np.where(c2 > 0, c2, 1)), 0.0)
        off = np.where(idx == mid5, off5, off)
    elif points != 3:
        raise ValueError(f"points must be 3 or 5, got {points}")
    off = np.where(idx == mid, np.clip(off, -0.5, 0.5), 0.0)
    return (alphas[idx] + off * step[0]).astype(np.float32)


def tenengrad_argmax_depth(stack: np.ndarray, alphas: np.ndarray, *, window: int = 7) -> np.ndarray:
    """Plain depth from focus: per pixel the α of maximal windowed Tenengrad (sub-step refined)."""
    return subsample_extremum(focus_volume(stack, window=window), alphas, minimum=False)
