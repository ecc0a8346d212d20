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
from typing import Any, NamedTuple

import numpy as np

from lfgraph_plugins.decode.dehex import dehex_maps, dehex_view
from lfgraph_plugins.decode.demosaic import demosaic, normalise_pattern
from lfgraph_plugins.decode.devignette import devignette, normalise_levels, white_reference, white_weight
from lfgraph_plugins.decode.models import DecodeOptions, LensletGeometry, RawLevels, models_from_keywords
from lfgraph_plugins.decode.resample import resample_views, view_steps
from lfgraph_plugins.decode.slice import aperture_mask

#: Names that moved to :mod:`lfgraph_plugins.decode.models` (deprecated aliases for one release).
_MOVED = {"needs_squaring": "lfgraph_plugins.decode.models", "DECODE_BAND_ROWS": "lfgraph_plugins.decode.models"}


def __getattr__(name: str):
    from lfgraph.core.deprecation import moved

    return moved(__name__, name, _MOVED)


class _Timer:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.start = time.perf_counter()

    @contextmanager
    def step(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0


class _Source(NamedTuple):
    """The demosaiced image the views are sampled from, its weight and the factor to [0, 1]."""

    image: np.ndarray
    weight: np.ndarray
    scale: float


def decode_lenslet(
    raw: np.ndarray,
    *,
    geometry: LensletGeometry | None = None,
    white: np.ndarray | None = None,
    dark: np.ndarray | None = None,
    levels: RawLevels | None = None,
    options: DecodeOptions | None = None,
    **keywords: Any,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Decode a raw lenslet image into a light field ``lf(u, v, y, x, channel)``.

    Parameters
    ----------
    raw : numpy.ndarray
        ``(row, col)`` raw mosaic (or mono image) as stored, e.g. uint16; a ``(row, col, 3)``
        image is taken as already demosaiced RGB.
    geometry : LensletGeometry, keyword-only
        The lenslet grid (raw pixel coordinates), views per axis, view step and aperture.
    white, dark : numpy.ndarray, keyword-only, optional
        White (flat-field) and dark frames of ``raw``'s shape, as stored.
    levels : RawLevels, keyword-only, optional
        Bayer pattern and black / white levels (default: mono, 0 … the dtype maximum).
    options : DecodeOptions, keyword-only, optional
        Devignetting, gain, interpolation, demosaic and band size.
    **keywords
        Deprecated flat form (``grid=, n_views=, bayer=, gain=`` …: the models' field names).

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
    TypeError
        Without a geometry, or when the models and the deprecated keywords are mixed.
    """
    geometry, levels, options = _models(geometry, levels, options, keywords)
    timer = _Timer()
    pattern = normalise_pattern(levels.bayer)
    raw, white, dark = _checked_frames(raw, white, dark, pattern=pattern)
    info: dict[str, Any] = {"bayer": pattern or ("RGB" if raw.ndim == 3 else "mono")}
    steps_run = ["normalise"]
    with timer.step("normalise"):
        image, white_n = _normalised(raw, white, dark, levels)
    with timer.step("devignette"):
        image, weight_src = _devignette(image, white_n, options, info=info, steps_run=steps_run,
                                        bayer=pattern is not None)
        del white_n
    with timer.step("demosaic"):
        source = _demosaiced(image, weight_src, pattern=pattern, edge_aware=options.edge_aware_demosaic)
        if pattern is not None:
            steps_run.append("demosaic")
        del image, weight_src
    steps_run += ["resample", "slice"] + (["dehex"] if geometry.squaring else [])
    steps = view_steps(geometry.grid, n_views=geometry.n_views, view_step=geometry.view_step)
    mask = aperture_mask(geometry.n_views, radius=geometry.aperture_radius, aspect=steps[0] / steps[1])
    lf, weight = _sampled_views(source, geometry, steps=steps, keep=np.argwhere(mask != 0), options=options,
                                timer=timer)
    del source
    with timer.step("mask"):
        weight = weight[..., 0]
        weight *= mask[:, :, None, None]
        if options.interpolation != "linear":  # cubic / Lanczos overshoot
            np.clip(lf, 0.0, 1.0, out=lf)
            np.clip(weight, 0.0, 1.0, out=weight)
    timer.seconds["total"] = time.perf_counter() - timer.start
    info.update({"steps": steps_run, "seconds": {k: round(v, 4) for k, v in timer.seconds.items()}})
    info.update(_geometry_info(geometry, steps=steps, views_masked=int((mask == 0).sum()),
                               interpolation=options.interpolation, devignetted="devignette" in steps_run))
    return lf, weight, info


def _models(geometry: LensletGeometry | None, levels: RawLevels | None, options: DecodeOptions | None,
            keywords: dict[str, Any]) -> tuple[LensletGeometry, RawLevels, DecodeOptions]:
    """The models as given (defaults for ``levels`` and ``options``), or from the deprecated keywords."""
    if keywords:
        if geometry is not None or levels is not None or options is not None:
            raise TypeError("decode_lenslet(): pass either geometry/levels/options or the deprecated flat "
                            f"keywords, not both (got {', '.join(sorted(keywords))})")
        return models_from_keywords(keywords)
    if geometry is None:
        raise TypeError("decode_lenslet() needs geometry=LensletGeometry(grid=…)")
    return geometry, levels or RawLevels(), options or DecodeOptions()


def _checked_frames(raw: Any, white: np.ndarray | None, dark: np.ndarray | None, *, pattern: str | None
                    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The raw, white and dark frames checked against each other, cropped to whole 2×2 Bayer cells."""
    raw = np.asarray(raw)
    pre_rgb = raw.ndim == 3
    if raw.ndim not in (2, 3) or (pre_rgb and raw.shape[2] != 3):
        raise ValueError(f"raw must be (row, col) or (row, col, 3), got shape {raw.shape}")
    if pre_rgb and pattern is not None:
        raise ValueError("raw is already RGB (3 channels) but a Bayer pattern was given")
    for name, frame in (("white", white), ("dark", dark)):
        if frame is not None and np.shape(frame) != raw.shape:
            raise ValueError(f"{name} image shape {np.shape(frame)} does not match the raw {raw.shape}")
    if pattern is not None and (raw.shape[0] % 2 or raw.shape[1] % 2):  # keep the 2×2 phase
        crop = (slice(0, raw.shape[0] // 2 * 2), slice(0, raw.shape[1] // 2 * 2))
        raw = raw[crop]
        white = None if white is None else np.asarray(white)[crop]
        dark = None if dark is None else np.asarray(dark)[crop]
    return raw, white, dark


def _normalised(raw: np.ndarray, white: np.ndarray | None, dark: np.ndarray | None, levels: RawLevels
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """The raw and the white image as float light in [0, 1] (black / dark removed)."""
    image = normalise_levels(raw, black_level=levels.black_level, white_level=levels.white_level, dark=dark)
    wb, ww = (levels.black_level, levels.white_level) if levels.white_levels is None else levels.white_levels
    white_n = None if white is None else normalise_levels(white, black_level=wb, white_level=ww, dark=dark)
    return image, white_n


def _devignette(image: np.ndarray, white_n: np.ndarray | None, options: DecodeOptions, *,
                info: dict[str, Any], steps_run: list[str], bayer: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """``image`` divided by the white image, times the gain, clipped to [0, 1]; and the white weight.

    Records ``white_peak`` and ``gain`` in ``info`` and ``"devignette"`` in ``steps_run`` when
    it ran; the weight of each raw pixel is ``None`` without a white image.
    """
    white_peak = None if white_n is None else white_reference(white_n)
    if white_n is not None and options.devignetting:
        image = devignette(image, white=white_n, floor=options.white_floor, clip=False, reference=white_peak)
        steps_run.append("devignette")
    gain = _auto_gain(image, white_n) if options.gain == "auto" else options.gain
    gain = float(gain)
    if gain != 1.0:
        image *= np.float32(gain)
    np.clip(image, 0.0, 1.0, out=image)
    weight_src = None
    if white_n is not None:
        info["white_peak"] = white_peak
        weight_src = white_weight(white_n, bayer=bayer)
    info["gain"] = gain
    return image, weight_src


def _demosaiced(image: np.ndarray, weight_src: np.ndarray | None, *, pattern: str | None, edge_aware: bool
                ) -> _Source:
    """The image to sample views from: demosaiced to 16-bit RGB for a Bayer sensor, else as is."""
    if pattern is not None:
        # 16-bit RGB (as LFToolbox): half the memory of float32; views are scaled on the fly
        src, scale = demosaic(image, pattern=pattern, edge_aware=edge_aware, out_dtype=np.uint16), 1 / 65535
    else:
        src, scale = image, 1.0
    if weight_src is None:  # in-image validity only
        weight_src = np.ones(src.shape[:2], dtype=np.float32)
    return _Source(src, weight_src, scale)


def _sampled_views(source: _Source, geometry: LensletGeometry, *, steps: tuple[float, float], keep: np.ndarray,
                   options: DecodeOptions, timer: _Timer) -> tuple[np.ndarray, np.ndarray]:
    """Resample, slice and de-hex the views ``keep`` (``(k, 2)`` cells) band by band into the outputs.

    Returns ``lf`` ``(p, p, n_rows, n_x, channel)`` and ``weight`` ``(p, p, n_rows, n_x, 1)``.
    """
    grid, p, n_x, interpolation = geometry.grid, int(geometry.n_views), geometry.n_x, options.interpolation
    n_ch = source.image.shape[2] if source.image.ndim == 3 else 1
    lf = np.zeros((p, p, grid.n_rows, n_x, n_ch), dtype=np.float32)
    weight = np.zeros((p, p, grid.n_rows, n_x, 1), dtype=np.float32)
    band = max(1, int(options.band_rows))
    for r0 in range(0, grid.n_rows, band):
        r1 = min(grid.n_rows, r0 + band)
        with timer.step("resample"):
            sample = dict(grid=grid, n_views=p, views=keep, steps=steps, rows=(r0, r1), interpolation=interpolation)
            views = resample_views(source.image, **sample)
            wviews = resample_views(source.weight, **sample)[..., None]
            if views.ndim == 3:
                views = views[..., None]
        if geometry.squaring:
            with timer.step("dehex"):
                map_x, map_y = dehex_maps(r1 - r0, grid.n_cols, hex_shift=geometry.hex_shift, x_scale=geometry.x_scale,
                                          first_row=r0, n_out=n_x)
                tmp = np.empty(views.shape[1:], dtype=np.float32)
                for k, (i, j) in enumerate(keep):
                    view = views[k]
                    if source.scale != 1.0:
                        view = np.multiply(view, np.float32(source.scale), out=tmp, casting="unsafe")
                    dehex_view(view, map_x=map_x, map_y=map_y, out=lf[i, j, r0:r1], interpolation=interpolation)
                    dehex_view(wviews[k], map_x=map_x, map_y=map_y, out=weight[i, j, r0:r1], interpolation=interpolation)
        else:
            with timer.step("slice"):
                for k, (i, j) in enumerate(keep):
                    np.multiply(views[k], np.float32(source.scale), out=lf[i, j, r0:r1], casting="unsafe")
                    weight[i, j, r0:r1] = wviews[k]
    return lf, weight


def _geometry_info(geometry: LensletGeometry, *, steps: tuple[float, float], views_masked: int, interpolation: str,
                   devignetted: bool) -> dict[str, Any]:
    """The geometry part of the decode record (view steps, squaring, output pixel pitch, aperture …)."""
    grid, squaring, radius = geometry.grid, geometry.squaring, geometry.aperture_radius
    return {
        "n_views": int(geometry.n_views),
        "view_step": {"y": steps[0], "x": steps[1]},
        "x_scale": geometry.x_scale if squaring else 1.0,
        "hex_shift": geometry.hex_shift,
        "output_pixel_pitch": {"y": grid.pitch_y, "x": grid.pitch_y if squaring else grid.pitch_x},
        "aperture_radius": float((geometry.n_views + 1) / 2 if radius is None else radius),
        "views_masked": views_masked,
        "interpolation": interpolation,
        "devignetted": devignetted,
        "squared_pixels": squaring,
    }


def _auto_gain(image: np.ndarray, white_n: np.ndarray | None) -> float:
    """Gain putting the 99.9th percentile of well-lit pixels at 0.9 (dim or over-bright captures)."""
    sample = image.reshape(-1)[::7]
    if white_n is not None:
        w = white_n.reshape(-1)[::7]
        sample = sample[w > 0.5 * float(np.percentile(w, 99.5))]
    top = float(np.percentile(sample, 99.9)) if sample.size else 0.0
    return 0.9 / top if top > 0 else 1.0
