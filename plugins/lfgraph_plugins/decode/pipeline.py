"""Kernel: the simple lenslet decode (Dansereau et al., CVPR 2013), composed from the step kernels.

normalise (dark / black, levels) → devignette (÷ white, in the Bayer domain) → demosaic →
resample (rotation + scale, lenslet centres on an integer grid) → slice (views) → de-hex and
square the pixels (hexagonal grids) → aperture mask.

The resample, slice and de-hex steps run in bands of lenslet rows written straight into the
output arrays, so the peak memory is about the demosaiced image plus the light field. Slicing
is fused into the resampling pass (:func:`~lfgraph_plugins.decode.resample.resample_views`
samples whole views, and only those inside the aperture mask); on a square grid the "slice"
time is the copy into the output, on a hexagonal one de-hexing writes the output directly.
:func:`~lfgraph_plugins.decode.resample.resample_lenslets` +
:func:`~lfgraph_plugins.decode.slice.slice_lenslets` give the same samples the LFToolbox way
(tested equal).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Any, Sequence

import numpy as np

from lfgraph_plugins.decode.dehex import dehex_maps, dehex_view, output_width
from lfgraph_plugins.decode.demosaic import demosaic, normalise_pattern
from lfgraph_plugins.decode.devignette import devignette, normalise_levels, white_reference, white_weight
from lfgraph_plugins.decode.resample import resample_views, view_steps
from lfgraph_plugins.decode.slice import aperture_mask
from lfgraph_plugins.lenslet.grid_model import GridModel

#: Lenslet rows per band of the resample → slice → de-hex loop.
DECODE_BAND_ROWS = 48


class _Timer:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def step(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0


def needs_squaring(grid: GridModel, *, x_scale: float) -> bool:
    """Whether the spatial axes need the de-hex / squaring pass.

    Always for a hexagonal grid; for a square one only when squaring would change the width by
    at least half a pixel (a 0.1 % pitch difference is not worth an interpolation's blur).
    """
    if grid.kind == "hex" and grid.hex_shift != 0:
        return True
    return abs(x_scale - 1.0) * grid.n_cols >= 0.5


def decode_lenslet(
    raw: np.ndarray,
    *,
    grid: GridModel,
    white: np.ndarray | None = None,
    dark: np.ndarray | None = None,
    bayer: str | None = None,
    black_level: float | Sequence[float] = 0.0,
    white_level: float | Sequence[float] | None = None,
    white_levels: tuple[Any, Any] | None = None,
    n_views: int = 15,
    view_step: float | None = None,
    aperture_radius: float | None = None,
    white_floor: float = 0.05,
    gain: float | str = 1.0,
    devignetting: bool = True,
    interpolation: str = "linear",
    edge_aware_demosaic: bool = False,
    band_rows: int = DECODE_BAND_ROWS,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Decode a raw lenslet image into a light field ``lf(u, v, y, x, channel)``.

    Parameters
    ----------
    raw : numpy.ndarray
        ``(row, col)`` raw mosaic (or mono image) as stored, e.g. uint16; a ``(row, col, 3)``
        image is taken as already demosaiced RGB.
    grid : GridModel, keyword-only
        Lenslet grid in raw pixel coordinates (from the white image).
    white, dark : numpy.ndarray, keyword-only, optional
        White (flat-field) and dark frames of ``raw``'s shape, as stored.
    bayer : str, keyword-only, optional
        Bayer pattern of the top-left 2×2 (``"GRBG"`` …); ``None`` / ``"mono"`` for a mono sensor.
    black_level, white_level : float or 2×2 per-site list, keyword-only
        Raw levels (``white_level`` defaults to the dtype maximum).
    white_levels : (black, white), keyword-only, optional
        Levels of the white image when they differ from the raw's.
    n_views : int, keyword-only
        Views per angular axis (15 for the Lytro Illum, 9 for the F01).
    view_step : float, keyword-only, optional
        Raw pixels between adjacent views; default ``pitch_x / (n_views + 1)``.
    aperture_radius : float, keyword-only, optional
        Circular view mask radius in view units (default ``(n_views + 1)/2``; ``inf`` disables).
        Masked views are 0 with weight 0.
    white_floor : float, keyword-only
        Divisor floor as a fraction of the white image's robust peak.
    gain : float or ``"auto"``, keyword-only
        Factor after devignetting (before clipping to [0, 1]); ``"auto"`` scales the 99.9th
        percentile of well-lit pixels to 0.9 — for captures much dimmer than their white image
        (fluorescence) or brighter (a sample brighter than the radiometry slide would clip).
    devignetting : bool, keyword-only
        Divide by ``white`` (when given).
    interpolation : str, keyword-only
        Resampling kernel (``"linear"``, ``"cubic"``).
    edge_aware_demosaic : bool, keyword-only
        OpenCV's edge-aware demosaic instead of bilinear.
    band_rows : int, keyword-only
        Lenslet rows per band.

    Returns
    -------
    lf : numpy.ndarray
        float32 ``(n_views, n_views, n_rows, n_x, channel)`` in [0, 1].
    weight : numpy.ndarray
        float32 ``(n_views, n_views, n_rows, n_x)`` in [0, 1]: the normalised white image at
        each sample (1 inside the image when there is no white image) times the aperture mask.
    info : dict
        JSON-serialisable record of the decode: ``seconds`` per step, ``steps`` run, and the
        geometry (view steps, ``x_scale``, output pixel pitch, …).

    Raises
    ------
    ValueError
        When shapes disagree or a parameter is out of range.
    """
    timer = _Timer()
    t_start = time.perf_counter()
    raw = np.asarray(raw)
    pattern = normalise_pattern(bayer)
    pre_rgb = raw.ndim == 3
    if raw.ndim not in (2, 3) or (pre_rgb and raw.shape[2] != 3):
        raise ValueError(f"raw must be (row, col) or (row, col, 3), got shape {raw.shape}")
    if pre_rgb and pattern is not None:
        raise ValueError("raw is already RGB (3 channels) but a Bayer pattern was given")
    for name, frame in (("white", white), ("dark", dark)):
        if frame is not None and np.shape(frame) != raw.shape:
            raise ValueError(f"{name} image shape {np.shape(frame)} does not match the raw {raw.shape}")
    if n_views < 1:
        raise ValueError(f"n_views must be ≥ 1, got {n_views}")
    if pattern is not None and (raw.shape[0] % 2 or raw.shape[1] % 2):  # keep the 2×2 phase
        crop = (slice(0, raw.shape[0] // 2 * 2), slice(0, raw.shape[1] // 2 * 2))
        raw = raw[crop]
        white = None if white is None else np.asarray(white)[crop]
        dark = None if dark is None else np.asarray(dark)[crop]
    steps_run: list[str] = []
    info: dict[str, Any] = {"bayer": pattern or ("RGB" if pre_rgb else "mono")}

    with timer.step("normalise"):
        image = normalise_levels(raw, black_level=black_level, white_level=white_level, dark=dark)
        wb, ww = (black_level, white_level) if white_levels is None else white_levels
        white_n = None if white is None else normalise_levels(white, black_level=wb, white_level=ww, dark=dark)
    steps_run.append("normalise")

    with timer.step("devignette"):
        white_peak = None if white_n is None else white_reference(white_n)
        if white_n is not None and devignetting:
            image = devignette(image, white=white_n, floor=white_floor, clip=False, reference=white_peak)
            steps_run.append("devignette")
        if gain == "auto":
            gain = _auto_gain(image, white_n)
        gain = float(gain)
        if gain != 1.0:
            image *= np.float32(gain)
        np.clip(image, 0.0, 1.0, out=image)
        weight_src = None
        if white_n is not None:
            info["white_peak"] = white_peak
            weight_src = white_weight(white_n, bayer=pattern is not None)
        del white_n
    info["gain"] = gain

    with timer.step("demosaic"):
        if pattern is not None:
            # 16-bit RGB (as LFToolbox): half the memory of float32; views are scaled on the fly
            src, scale = demosaic(image, pattern=pattern, edge_aware=edge_aware_demosaic, out_dtype=np.uint16), 1 / 65535
            steps_run.append("demosaic")
        else:
            src, scale = image, 1.0
        del image
        if weight_src is None:  # in-image validity only
            weight_src = np.ones(src.shape[:2], dtype=np.float32)
    n_ch = src.shape[2] if src.ndim == 3 else 1

    steps = view_steps(grid, n_views=n_views, view_step=view_step)
    x_scale = grid.pitch_x / grid.pitch_y  # 2/√3 on a regular hexagonal grid
    squaring = needs_squaring(grid, x_scale=x_scale)
    n_x = output_width(grid.n_cols, x_scale=x_scale) if squaring else grid.n_cols
    hex_shift = grid.hex_shift if grid.kind == "hex" else 0.0
    mask = aperture_mask(n_views, radius=aperture_radius, aspect=steps[0] / steps[1])
    skip = mask == 0
    p = int(n_views)
    lf = np.zeros((p, p, grid.n_rows, n_x, n_ch), dtype=np.float32)
    weight = np.zeros((p, p, grid.n_rows, n_x, 1), dtype=np.float32)
    band = max(1, int(band_rows))
    keep = np.argwhere(~skip)  # (k, 2) view cells (i, j) inside the aperture
    steps_run += ["resample", "slice"] + (["dehex"] if squaring else [])
    for r0 in range(0, grid.n_rows, band):
        r1 = min(grid.n_rows, r0 + band)
        with timer.step("resample"):
            views = resample_views(src, grid=grid, n_views=p, views=keep, steps=steps, rows=(r0, r1), interpolation=interpolation)
            wviews = resample_views(weight_src, grid=grid, n_views=p, views=keep, steps=steps, rows=(r0, r1),
                                    interpolation=interpolation)[..., None]
            if views.ndim == 3:
                views = views[..., None]
        if squaring:
            with timer.step("dehex"):
                map_x, map_y = dehex_maps(r1 - r0, grid.n_cols, hex_shift=hex_shift, x_scale=x_scale, first_row=r0, n_out=n_x)
                tmp = np.empty(views.shape[1:], dtype=np.float32)
                for k, (i, j) in enumerate(keep):
                    view = views[k]
                    if scale != 1.0:
                        view = np.multiply(view, np.float32(scale), out=tmp, casting="unsafe")
                    dehex_view(view, map_x=map_x, map_y=map_y, out=lf[i, j, r0:r1], interpolation=interpolation)
                    dehex_view(wviews[k], map_x=map_x, map_y=map_y, out=weight[i, j, r0:r1], interpolation=interpolation)
        else:
            with timer.step("slice"):
                for k, (i, j) in enumerate(keep):
                    np.multiply(views[k], np.float32(scale), out=lf[i, j, r0:r1], casting="unsafe")
                    weight[i, j, r0:r1] = wviews[k]
    del views, wviews
    del src, weight_src
    with timer.step("mask"):
        weight = weight[..., 0]
        weight *= mask[:, :, None, None]
        if interpolation != "linear":  # cubic / Lanczos overshoot
            np.clip(lf, 0.0, 1.0, out=lf)
            np.clip(weight, 0.0, 1.0, out=weight)
    timer.seconds["total"] = time.perf_counter() - t_start
    info.update(
        {
            "steps": steps_run,
            "seconds": {k: round(v, 4) for k, v in timer.seconds.items()},
            "n_views": p,
            "view_step": {"y": steps[0], "x": steps[1]},
            "x_scale": x_scale if squaring else 1.0,
            "hex_shift": hex_shift,
            "output_pixel_pitch": {"y": grid.pitch_y, "x": grid.pitch_y if squaring else grid.pitch_x},
            "aperture_radius": float((n_views + 1) / 2 if aperture_radius is None else aperture_radius),
            "views_masked": int(skip.sum()),
            "interpolation": interpolation,
            "devignetted": "devignette" in steps_run,
            "squared_pixels": squaring,
        }
    )
    return lf, weight, info


def _auto_gain(image: np.ndarray, white_n: np.ndarray | None) -> float:
    """Gain putting the 99.9th percentile of well-lit pixels at 0.9 (dim or over-bright captures)."""
    sample = image.reshape(-1)[::7]
    if white_n is not None:
        w = white_n.reshape(-1)[::7]
        sample = sample[w > 0.5 * float(np.percentile(w, 99.5))]
    top = float(np.percentile(sample, 99.9)) if sample.size else 0.0
    return 0.9 / top if top > 0 else 1.0
