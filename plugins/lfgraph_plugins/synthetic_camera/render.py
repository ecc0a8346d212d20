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
``default_rng([seed, stream, row])``, so any band or ``rows`` subset of a frame is identical to
the same rows of the whole frame. Rendering runs in bands of ``band_rows`` sensor rows on
``threads`` threads, which bounds the memory (≈ 150 MB of temporaries per thread for a
7728-px-wide band of 48 rows at 2 × 2 sub-samples; a full frame peaks at ≈ 1.1 GB RSS). Each
pixel sees only through its nearest lenslet: where micro-images overlap (f/2 with the 40.6 µm
MLA–sensor distance: radius 7.25 px against the 7.14 px half pitch) the neighbour's light is
dropped, as a hexagonal lenslet aperture would.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from lfgraph_plugins.synthetic_camera.optics import Optics, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.scene import Plane, resolve_scene, shade

#: GRBG: colour index (0 R, 1 G, 2 B) of the 2×2 sites (row % 2, col % 2).
BAYER_SITES = {"GRBG": ((1, 0), (2, 1))}
_CAPTURE, _WHITE = 0, 1


def bayer_channels(shape: tuple[int, int], pattern: str = "GRBG", *, row0: int = 0) -> np.ndarray:
    """``(rows, cols)`` int8 colour index of each pixel (rows start at sensor row ``row0``)."""
    sites = np.asarray(BAYER_SITES[pattern], np.int8)
    r = (np.arange(shape[0]) + row0) % 2
    c = np.arange(shape[1]) % 2
    return sites[r[:, None], c[None, :]]


def render_capture(camera: CameraParams, scene: SceneParams, *, rows: tuple[int, int] | None = None,
                   seed: int = 0, planes: list[Plane] | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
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

    Returns
    -------
    raw, white : numpy.ndarray
        ``(rows, cols)`` uint16 Bayer GRBG mosaics in ``[0, 2^bits − 1]``.
    truth : dict
        :func:`~.ideal.ground_truth` of the capture.
    """
    from lfgraph_plugins.synthetic_camera.ideal import ground_truth

    planes = resolve_scene(camera, scene, optics(camera)) if planes is None else planes
    e_scene, e_white = render_irradiance(camera, planes, rows=rows)
    r0 = 0 if rows is None else int(rows[0])
    raw = to_digital(camera, e_scene, exposure=camera.exposure, noise=camera.noise, seed=seed,
                     stream=_CAPTURE, row0=r0)
    white = to_digital(camera, e_white, exposure=camera.white_exposure, noise=camera.white_noise,
                       seed=seed, stream=_WHITE, row0=r0)
    return raw, white, ground_truth(camera, scene, planes=planes)


def render_irradiance(camera: CameraParams, planes: list[Plane] | None, *,
                      rows: tuple[int, int] | None = None) -> tuple[np.ndarray | None, np.ndarray]:
    """Pixel irradiance of the scene (in each pixel's Bayer colour) and of the white diffuser.

    ``planes`` ``None`` renders the white image only (the first result is then ``None``).
    Returns float32 ``(rows, cols)`` arrays (1 = a white surface at a micro-image centre).
    """
    opt = optics(camera)
    r0, r1 = (0, camera.height) if rows is None else (int(rows[0]), int(rows[1]))
    if not 0 <= r0 < r1 <= camera.height:
        raise ValueError(f"rows [{r0}, {r1}) outside the sensor's {camera.height} rows")
    e_white = np.empty((r1 - r0, camera.width), np.float32)
    e_scene = None if planes is None else np.empty_like(e_white)
    step = camera.band_rows
    bands = [(b, min(r1, b + step)) for b in range(r0, r1, step)]

    def run(band):
        b0, b1 = band
        s, w = _band(opt, planes, b0, b1)
        e_white[b0 - r0:b1 - r0] = w
        if e_scene is not None:
            e_scene[b0 - r0:b1 - r0] = s
    if camera.threads > 1 and len(bands) > 1:
        with ThreadPoolExecutor(max_workers=camera.threads) as pool:
            list(pool.map(run, bands))
    else:
        for band in bands:
            run(band)
    return e_scene, e_white


def _band(opt: Optics, planes: list[Plane] | None, r0: int, r1: int) -> tuple[np.ndarray | None, np.ndarray]:
    """Irradiance of sensor rows ``[r0, r1)``: ``(scene or None, white)``."""
    cam, gm = opt.camera, opt.grid
    n_s = cam.supersample
    sub = ((np.arange(n_s) + 0.5) / n_s - 0.5).astype(np.float32)
    nr, nc = r1 - r0, cam.width
    shape = (nr, nc, n_s, n_s)
    y = np.broadcast_to((np.arange(r0, r1, dtype=np.float32)[:, None, None, None] + sub[None, None, :, None]),
                        shape).reshape(-1)
    x = np.broadcast_to((np.arange(nc, dtype=np.float32)[None, :, None, None] + sub[None, None, None, :]),
                        shape).reshape(-1)
    cos, sin = np.float32(math.cos(gm.rotation)), np.float32(math.sin(gm.rotation))
    gy, gx = y - np.float32(gm.offset_y), x - np.float32(gm.offset_x)
    lx = cos * gx + sin * gy
    ly = cos * gy - sin * gx
    del gx, gy
    # nearest lattice point: it is in one of the two rows bracketing ly
    px_, py_, hs = np.float32(gm.pitch_x), np.float32(gm.pitch_y), np.float32(gm.hex_shift)
    best_d2 = dlx = dly = None
    ra = np.floor(ly / py_).astype(np.int32)
    for r in (ra, ra + 1):
        shift = np.where(r % 2 == 1, hs, np.float32(0))
        c = np.rint(lx / px_ - shift)
        ex = lx - (c + shift) * px_
        ey = ly - r.astype(np.float32) * py_
        d2 = ex * ex + ey * ey
        if best_d2 is None:
            best_d2, dlx, dly = d2, ex, ey
        else:
            closer = d2 < best_d2
            best_d2 = np.where(closer, d2, best_d2)
            dlx, dly = np.where(closer, ex, dlx), np.where(closer, ey, dly)
    del lx, ly, ra
    inside = best_d2 <= np.float32((opt.mi_radius / opt.pix) ** 2)
    ddx = cos * dlx - sin * dly  # δ_rel in raw (x, y) pixels
    ddy = sin * dlx + cos * dly
    del dlx, dly, best_d2
    pix, g = np.float32(opt.pix), np.float32(opt.g)
    mx = (x - ddx - np.float32(opt.pp[1])) * pix
    my = (y - ddy - np.float32(opt.pp[0])) * pix
    del x, y
    one_g = np.float32(1.0) - g
    dx = ddx * pix + mx * one_g
    dy = ddy * pix + my * one_g
    tan2 = (dx * dx + dy * dy) / np.float32(opt.mla_sensor ** 2)
    weight = np.where(inside, np.float32(1.0) / (np.float32(1.0) + tan2) ** 2, np.float32(0.0))
    del tan2, inside, ddx, ddy
    norm = np.float32(1.0 / (n_s * n_s))
    e_white = weight.reshape(nr, nc, n_s * n_s).sum(-1) * norm
    if planes is None:
        return None, e_white
    lit = np.flatnonzero(weight > 0)
    chan = np.broadcast_to(bayer_channels((nr, nc), cam.bayer, row0=r0)[:, :, None, None], shape).reshape(-1)
    rad = np.zeros(weight.shape, np.float32)
    near = [p for p in planes if p.may_hit(r0 - 1, r1 + 1)]  # skip objects this band cannot see
    rad[lit] = shade(near, g * mx[lit], g * my[lit], dx[lit], dy[lit], chan[lit])
    e_scene = (rad * weight).reshape(nr, nc, n_s * n_s).sum(-1) * norm
    return e_scene, e_white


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
    resp = np.asarray(camera.channel_response, np.float32)
    chan = bayer_channels(irradiance.shape, camera.bayer, row0=row0)
    frac = irradiance * np.float32(exposure) * resp[chan]
    span = float(camera.white_level - camera.black_level)
    top = float((1 << camera.bits) - 1)
    out = np.empty(irradiance.shape, np.uint16)
    for i in range(irradiance.shape[0]):
        row = frac[i].astype(np.float64)
        if noise:
            rng = np.random.default_rng([int(seed), int(stream), int(row0 + i)])
            electrons = rng.poisson(np.clip(row, 0, None) * camera.full_well_e).astype(np.float64)
            if camera.read_noise_e > 0:
                electrons += rng.normal(0.0, camera.read_noise_e, row.shape)
            row = electrons / camera.full_well_e
        dn = camera.black_level + span * row
        out[i] = np.clip(np.rint(dn), 0, top).astype(np.uint16)
    return out
