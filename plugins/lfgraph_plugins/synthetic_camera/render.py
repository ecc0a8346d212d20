"""Kernel: render the raw Bayer mosaic and the white image of the synthetic plenoptic camera.

Each sensor pixel is integrated over its area by ``supersample × supersample`` sub-samples.
A sub-sample at raw ``s`` belongs to the nearest micro-image centre ``m`` of the
:class:`GridModel` (its hexagonal cell — the lenslet aperture); with ``δ_rel = s − m`` it
receives light iff ``|δ_rel|`` is within the micro-image radius (the image of the aperture
stop), weighted by the natural vignetting ``cos⁴θ`` of its ray (``tan θ = |δ|/L_m`` at the
sensor), and sees the radiance :func:`~.scene.shade` returns for the ray through the lenslet
centre. So pixels near the micro-image border get less light and the corner views are dim, as
on a real Illum. The irradiance ``E`` (1 for a white diffuser at a micro-image centre) becomes

    DN = black + (white − black) · exposure · response[channel] · E

with photon (Poisson, ``full_well_e`` electrons at ``E·exposure = 1``) and read noise when
enabled, rounded and clipped to the 10-bit range. The white image is the same camera seeing a
uniform white diffuser (``E`` = the vignetting alone). Noise is drawn per sensor row from
``default_rng([seed, stream, row])``, so any ``rows`` subset of a frame is identical to the
same rows of the whole frame. The integration runs in the compiled :mod:`.kernels` on
``threads`` threads (bands of :data:`RENDER_BAND_ROWS` sensor rows from a shared queue, one
progress step each; no frame-sized temporaries; a full frame peaks at ≈ 1.2 GB RSS with its
ideal light field) and is bit-identical to the numpy formulation it replaced; ``band_rows``
only groups rows for culling the objects a band cannot see. Each
pixel sees only through its nearest lenslet: where micro-images overlap (f/2 with the 40.6 µm
MLA–sensor distance: radius 7.25 px against the 7.14 px half pitch) the neighbour's light is
dropped, as a hexagonal lenslet aperture would.
"""

from __future__ import annotations

import math
import numpy as np

from lfgraph_plugins.synthetic_camera.bands import ProgressFn, band_ranges, kernel_threads, run_bands
from lfgraph_plugins.synthetic_camera.optics import Optics, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.scene import Plane, pack_scene, resolve_scene

#: GRBG: colour index (0 R, 1 G, 2 B) of the 2×2 sites (row % 2, col % 2).
BAYER_SITES = {"GRBG": ((1, 0), (2, 1))}
_CAPTURE, _WHITE = 0, 1
_DIGITAL_ROWS = 256  # rows converted per block (bounds the float64 temporaries)
#: Sensor rows per render task (and progress step): small enough to balance 2 threads and move
#: the progress bar, large enough that the per-call overhead (≈ 10 µs) is negligible.
RENDER_BAND_ROWS = 16


def bayer_channels(shape: tuple[int, int], pattern: str = "GRBG", *, row0: int = 0) -> np.ndarray:
    """``(rows, cols)`` int8 colour index of each pixel (rows start at sensor row ``row0``)."""
    sites = np.asarray(BAYER_SITES[pattern], np.int8)
    r = (np.arange(shape[0]) + row0) % 2
    c = np.arange(shape[1]) % 2
    return sites[r[:, None], c[None, :]]


def render_capture(camera: CameraParams, scene: SceneParams, *, rows: tuple[int, int] | None = None,
                   seed: int = 0, planes: list[Plane] | None = None,
                   progress: ProgressFn | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Render a raw capture of ``scene`` and the matching white image.

    Parameters
    ----------
    camera : CameraParams
        The camera (sensor size, optics, MLA, levels, noise).
    scene : SceneParams
        Objects and background.
    rows : (int, int), keyword-only, optional
        Half-open range of sensor rows to render (default all): identical to those rows of the
        full frame.
    seed : int, keyword-only
        Noise seed.
    planes : list of Plane, keyword-only, optional
        ``scene`` already resolved by :func:`~.scene.resolve_scene` (saves rebuilding textures).
    progress : callable, keyword-only, optional
        ``progress(done, total)`` per band of :data:`RENDER_BAND_ROWS` sensor rows rendered.

    Returns
    -------
    raw, white : numpy.ndarray
        ``(rows, cols)`` uint16 Bayer GRBG mosaics in ``[0, 2^bits − 1]``.
    truth : dict
        :func:`~.ideal.ground_truth` of the capture.
    """
    from lfgraph_plugins.synthetic_camera.ideal import ground_truth

    planes = resolve_scene(camera, scene, optics(camera)) if planes is None else planes
    e_scene, e_white = render_irradiance(camera, planes, rows=rows, progress=progress)
    r0 = 0 if rows is None else int(rows[0])
    raw = to_digital(camera, e_scene, exposure=camera.exposure, noise=camera.noise, seed=seed,
                     stream=_CAPTURE, row0=r0)
    white = to_digital(camera, e_white, exposure=camera.white_exposure, noise=camera.white_noise,
                       seed=seed, stream=_WHITE, row0=r0)
    return raw, white, ground_truth(camera, scene, planes=planes)


def render_bands(camera: CameraParams, *, rows: tuple[int, int] | None = None) -> int:
    """How many bands (progress steps) :func:`render_irradiance` renders ``rows`` in."""
    r0, r1 = (0, camera.height) if rows is None else (int(rows[0]), int(rows[1]))
    return len(band_ranges(max(r1 - r0, 0), RENDER_BAND_ROWS))


def render_irradiance(camera: CameraParams, planes: list[Plane] | None, *,
                      rows: tuple[int, int] | None = None, progress: ProgressFn | None = None,
                      done: int = 0, total: int | None = None) -> tuple[np.ndarray | None, np.ndarray]:
    """Pixel irradiance of the scene (in each pixel's Bayer colour) and of the white diffuser.

    ``planes`` ``None`` renders the white image only (the first result is then ``None``).
    Returns float32 ``(rows, cols)`` arrays (1 = a white surface at a micro-image centre).
    Runs the compiled :func:`.kernels.render_band` on bands of :data:`RENDER_BAND_ROWS` rows,
    ``camera.threads`` at a time (:func:`.bands.run_bands`), calling ``progress(done, total)``
    after each band (``done`` / ``total`` as there: a count shared with other steps).
    """
    from lfgraph_plugins.synthetic_camera import kernels

    opt = optics(camera)
    r0, r1 = (0, camera.height) if rows is None else (int(rows[0]), int(rows[1]))
    if not 0 <= r0 < r1 <= camera.height:
        raise ValueError(f"rows [{r0}, {r1}) outside the sensor's {camera.height} rows")
    e_white = np.empty((r1 - r0, camera.width), np.float32)
    e_scene = np.empty((r1 - r0, camera.width), np.float32) if planes is not None else np.empty((1, 1), np.float32)
    scene = pack_scene(planes or [], opt)
    n_s = camera.supersample
    sub = ((np.arange(n_s) + 0.5) / n_s - 0.5).astype(np.float32)
    sites = np.asarray(BAYER_SITES[camera.bayer], np.int64)
    geo = geometry_vector(opt)
    skip = _skip_mask(planes or [], r0, r1, camera.band_rows)
    shade_scene = planes is not None
    render_band = kernels.render_band_general if kernels.is_general(scene.lens) else kernels.render_band

    def band(start: int, stop: int) -> None:
        render_band(r0 + start, stop - start, camera.width, sub, geo, sites, skip[start:stop], shade_scene, *scene,
                    e_scene[start:stop] if shade_scene else e_scene, e_white[start:stop])

    run_bands(band, r1 - r0, band=RENDER_BAND_ROWS, threads=kernel_threads(camera.threads), progress=progress, done=done,
              total=total)
    return (e_scene if planes is not None else None), e_white


def geometry_vector(opt: Optics) -> np.ndarray:
    """The float32 constants of :func:`.kernels.subsample_ray` (grid, stop, optics)."""
    gm = opt.grid
    return np.array([math.cos(gm.rotation), math.sin(gm.rotation), gm.offset_y, gm.offset_x,
                     gm.pitch_x, gm.pitch_y, gm.hex_shift, (opt.mi_radius / opt.pix) ** 2,
                     opt.pix, opt.g, opt.pp[0], opt.pp[1], opt.mla_sensor ** 2, 1.0], np.float32)


def _skip_mask(planes: list[Plane], r0: int, r1: int, band_rows: int) -> np.ndarray:
    """``(rows, planes)`` bool: the planes that the band of ``band_rows`` rows holding each row cannot see."""
    skip = np.zeros((r1 - r0, max(len(planes), 1)), np.bool_)
    for b0 in range(r0, r1, band_rows):
        b1 = min(r1, b0 + band_rows)
        skip[b0 - r0:b1 - r0, :len(planes)] = [not p.may_hit(b0 - 1, b1 + 1) for p in planes]
    return skip


def to_digital(camera: CameraParams, irradiance: np.ndarray, *, exposure: float, noise: bool, seed: int,
               stream: int, row0: int = 0) -> np.ndarray:
    """Convert irradiance (in each pixel's colour) to raw values, with optional noise.

    Parameters
    ----------
    camera : CameraParams
        Levels, channel responses, full well and read noise.
    irradiance : numpy.ndarray
        ``(rows, cols)`` float32 from :func:`render_irradiance`.
    exposure : float, keyword-only
        Fraction of the level range a white surface at a micro-image centre reaches (green).
    noise : bool, keyword-only
        Add photon (Poisson) and read (Gaussian) noise.
    seed, stream : int, keyword-only
        Noise seed and stream (capture 0, white 1).
    row0 : int, keyword-only
        Sensor row of ``irradiance[0]`` (Bayer phase and noise stream per row).

    Returns
    -------
    numpy.ndarray
        ``(rows, cols)`` uint16.
    """
    if int(seed) < 0:
        raise ValueError(f"seed must be ≥ 0, got {seed}")
    from lfgraph_plugins.synthetic_camera.sensor_kernels import digital_numbers, exposure_levels

    resp = np.asarray(camera.channel_response, np.float32)
    sites = np.asarray(BAYER_SITES[camera.bayer], np.int64)
    span = float(camera.white_level - camera.black_level)
    top = float((1 << camera.bits) - 1)
    irradiance = np.ascontiguousarray(irradiance, np.float32)
    out = np.empty(irradiance.shape, np.uint16)
    for b0 in range(0, irradiance.shape[0], _DIGITAL_ROWS):
        b1 = min(irradiance.shape[0], b0 + _DIGITAL_ROWS)
        level = np.empty((b1 - b0, irradiance.shape[1]), np.float64)
        exposure_levels(irradiance[b0:b1], np.float32(exposure), resp, sites, row0 + b0, level)
        if noise:  # the draws stay per row (one stream per sensor row); the arithmetic is compiled
            for i in range(b1 - b0):
                rng = np.random.default_rng([int(seed), int(stream), int(row0 + b0 + i)])
                electrons = rng.poisson(np.clip(level[i], 0, None) * camera.full_well_e).astype(np.float64)
                if camera.read_noise_e > 0:
                    electrons += rng.normal(0.0, camera.read_noise_e, electrons.shape)
                level[i] = electrons
        digital_numbers(level, float(camera.full_well_e) if noise else 1.0, float(camera.black_level), span, top,
                        out[b0:b1])
    return out
