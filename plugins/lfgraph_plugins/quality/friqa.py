"""Kernels: full-reference image quality (paper §2.3.2, Table 8): PSNR and SSIM.

Both take ``(reference, test, *, data_range)``: two ``(y, x)`` or ``(y, x, channel)`` numpy
images of the same shape and an explicit ``data_range`` (the peak-to-peak span of valid values:
1.0 for lfgraph's linear [0, 1] data, 255 for 8-bit images) rather than guessing it from the
dtype or the data; both return a float.
"""

from __future__ import annotations

import numpy as np
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

#: SSIM settings of Wang et al. 2004 (paper ref. 74) and MATLAB's ``ssim``: an 11×11 Gaussian
#: window of σ = 1.5, K1 = 0.01, K2 = 0.03, population (not sample) covariances.
SSIM_SIGMA = 1.5
SSIM_WINDOW = 11


def _checked(reference, test, data_range, what: str) -> tuple[np.ndarray, np.ndarray, float]:
    """The float64 image pair and the ``data_range`` of a full-reference metric, checked."""
    reference = np.asarray(reference, dtype=np.float64)
    test = np.asarray(test, dtype=np.float64)
    if reference.shape != test.shape:
        raise ValueError(f"{what}: reference has shape {reference.shape} but test has shape {test.shape}")
    if reference.ndim not in (2, 3):
        raise ValueError(f"{what}: expected (y, x) or (y, x, channel) images, got shape {reference.shape}")
    data_range = float(data_range)
    if not (np.isfinite(data_range) and data_range > 0):
        raise ValueError(f"data_range must be a positive finite number, got {data_range}")
    return reference, test, data_range


def psnr(reference: np.ndarray, test: np.ndarray, *, data_range: float) -> float:
    """Peak signal-to-noise ratio ``10·log10(data_range² / MSE)`` in dB (paper ref. 73).

    The MSE is taken over all pixels and channels. Identical images give ``inf``.
    """
    reference, test, data_range = _checked(reference, test, data_range, "PSNR")
    if np.array_equal(reference, test):
        return float("inf")
    return float(peak_signal_noise_ratio(reference, test, data_range=data_range))


def ssim(reference: np.ndarray, test: np.ndarray, *, data_range: float) -> float:
    """Mean structural similarity (Wang et al. 2004, paper ref. 74).

    ``skimage.metrics.structural_similarity`` with a Gaussian window (σ = 1.5, 11×11),
    population covariances and the given ``data_range``; for colour the per-channel SSIMs are
    averaged (``channel_axis=-1``). The mean is over the positions where the whole window fits
    (skimage crops a 5-pixel border), so the images need at least 11×11 pixels.
    """
    reference, test, data_range = _checked(reference, test, data_range, "SSIM")
    if min(reference.shape[:2]) < SSIM_WINDOW:
        raise ValueError(
            f"SSIM needs images of at least {SSIM_WINDOW}×{SSIM_WINDOW} pixels, got {reference.shape[:2]}"
        )
    if reference.ndim == 3 and reference.shape[2] == 1:
        reference, test = reference[..., 0], test[..., 0]
    channel_axis = -1 if reference.ndim == 3 else None
    return float(
        structural_similarity(
            reference,
            test,
            data_range=data_range,
            channel_axis=channel_axis,
            gaussian_weights=True,
            sigma=SSIM_SIGMA,
            use_sample_covariance=False,
        )
    )
