"""Kernel: the ground truth of a synthetic capture — ideal light field, its weight, α and ROIs.

The ideal light field is what a perfect decoder returns (lfgraph conventions,
:mod:`lfgraph.model`): ``lf(u, v, y, x, channel)`` is the radiance of the ray through the
(virtual) lenslet whose micro-image centre is decoded pixel ``(y, x)`` — grid-frame
``(x·spacing, y·spacing)`` from lenslet (0, 0), de-hexed — and the sensor point at grid-frame
offset ``(u·step_y, v·step_x)`` from that centre (:class:`~.params.DecodeGrid`; by default the
sampling of ``lfgraph_plugins.decode``). It is point-sampled and noise-free; the ``weight``
is the white image there relative to an on-axis micro-image centre (0 outside the stop image or
the lenslet's hexagonal cell, ``cos⁴θ`` inside). Each plane at distance ``z`` is sharp at
``α(z) = κ(z)·step/spacing`` (see :mod:`.optics`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lfgraph.model import view_offsets
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.synthetic_camera.bands import ProgressFn, band_ranges, kernel_threads, run_bands
from lfgraph_plugins.synthetic_camera.optics import Optics, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.scene import Plane, pack_scene, resolve_scene

ROI_MARGIN = 2
#: Image rows (of all views, one view after another) per ideal-light-field task / progress step.
IDEAL_BAND_ROWS = 64
ALPHA_FORMULA = ("alpha(z) = kappa(z) * view_step / spacing, kappa(z) = B_z / (g * (P_z - B_z * P_s / B_s)), "
                 "P_z = 1 - z/f, B_z = (L_M * P_z + z) / L_m; telecentric (stop in the front focal plane): "
                 "kappa(z) = (L_M - f*z/(z - f)) / L_m")


def for_grid(opt: Optics, grid: GridModel | None) -> Optics:
    """``opt`` with its decoded pixels laid on ``grid`` (e.g. a decoder's estimated grid).

    The decoded sampling follows lfgraph's decoder on that grid: spacing ``grid.pitch_y``,
    ``grid.n_rows × ceil(n_cols·pitch_x/pitch_y)`` pixels, origin its lenslet (0, 0); the view
    steps stay the camera's (the same micro-image offsets). ``None`` returns ``opt``.
    """
    if grid is None:
        return opt
    nx = max(1, math.ceil(grid.n_cols * grid.pitch_x / grid.pitch_y - 1e-6))
    return dataclasses.replace(opt, grid=grid, spacing=grid.pitch_y, decoded_shape=(grid.n_rows, nx))


def _decoded_centres(opt: Optics) -> tuple[np.ndarray, np.ndarray]:
    """Physical (axis-relative, m) micro-image centres ``(my, mx)`` of every decoded pixel."""
    ny, nx = opt.decoded_shape
    y, x = opt.decoded_to_raw(np.arange(ny, dtype=float)[:, None], np.arange(nx, dtype=float)[None, :])
    return (y - opt.pp[0]) * opt.pix, (x - opt.pp[1]) * opt.pix


def ideal_light_field(camera: CameraParams, scene: SceneParams, *, out: np.ndarray | None = None,
                      planes: list[Plane] | None = None, grid: GridModel | None = None,
                      progress: ProgressFn | None = None, done: int = 0, total: int | None = None) -> np.ndarray:
    """Return the ideal decoded light field of a capture.

    Parameters
    ----------
    camera, scene : CameraParams, SceneParams
        As given to :func:`~.render.render_capture`.
    out : numpy.ndarray, keyword-only, optional
        float32 destination ``(n_views, n_views, ny, nx, 3)`` (e.g. a ``numpy.lib.format``
        memmap for a full frame: 1.1 GB).
    planes : list of Plane, keyword-only, optional
        Already resolved planes (saves rebuilding the textures).
    grid : GridModel, keyword-only, optional
        Lay the decoded pixels on this grid instead of the camera's (see :func:`for_grid`).
    progress : callable, keyword-only, optional
        ``progress(done, total)`` after each band of :data:`IDEAL_BAND_ROWS` image rows (the
        views' rows one after another; see :func:`ideal_bands`); ``done`` / ``total`` as in
        :func:`.bands.run_bands` (a count shared with the render).

    Returns
    -------
    numpy.ndarray
        float32 ``(u, v, y, x, channel)`` radiance (linear, white diffuser = 1), RGB.
    """
    opt = optics(camera)
    planes = resolve_scene(camera, scene, opt) if planes is None else planes
    opt = for_grid(opt, grid)
    n = camera.decode.n_views
    ny, nx = opt.decoded_shape
    shape = (n, n, ny, nx, 3)
    if out is None:
        out = np.empty(shape, np.float32)
    elif out.shape != shape or out.dtype != np.float32:
        raise ValueError(f"out must be float32 of shape {shape}, got {out.dtype} {out.shape}")
    from lfgraph_plugins.synthetic_camera import ideal_kernels, kernels

    my, mx = _decoded_centres(opt)
    g = opt.g
    cy, cx = (g * my).astype(np.float32), (g * mx).astype(np.float32)
    offs = view_offsets(n)
    ij = np.array([(i, j) for i in range(n) for j in range(n)], np.int64).reshape(-1, 2)
    d = np.array([opt.view_offset_raw(offs[i], offs[j]) for i, j in ij]).reshape(-1, 2) * opt.pix
    scene = pack_scene(planes, optics(camera))
    if len(scene.p):
        ideal_views = ideal_kernels.ideal_views_general if kernels.is_general(scene.lens) else ideal_kernels.ideal_views
        args = (*scene, cx, cy, np.ascontiguousarray(d[:, 1]), np.ascontiguousarray(d[:, 0]),
                np.ascontiguousarray(mx * (1 - g)), np.ascontiguousarray(my * (1 - g)),
                ij[:, 0].copy(), ij[:, 1].copy())
        run_bands(lambda t0, t1: ideal_views(*args, t0, t1, out), len(ij) * ny, band=IDEAL_BAND_ROWS,
                  threads=kernel_threads(camera.threads), progress=progress, done=done, total=total)
    else:
        out[...] = 0
        if progress is not None:
            progress(done + ideal_bands(camera), total if total is not None else done + ideal_bands(camera))
    return out


def ideal_bands(camera: CameraParams) -> int:
    """How many bands (progress steps) :func:`ideal_light_field` renders in."""
    n = camera.decode.n_views
    return len(band_ranges(n * n * optics(camera).decoded_shape[0], IDEAL_BAND_ROWS))


def ideal_weight(camera: CameraParams, *, grid: GridModel | None = None) -> np.ndarray:
    """Return the ``(u, v, y, x)`` float32 weight of the ideal light field (see the module docstring)."""
    opt = optics(camera)
    gm_true = opt.grid
    opt = for_grid(opt, grid)
    gm = gm_true
    n = camera.decode.n_views
    my, mx = _decoded_centres(opt)
    offs = view_offsets(n)
    from lfgraph_plugins.synthetic_camera.sensor_kernels import stop_weight

    out = np.zeros((n * n,) + opt.decoded_shape, np.float32)
    # Voronoi cell of the lattice: |δ·a| ≤ |a|²/2 for the three neighbour vectors a (grid frame)
    nbrs = ((gm.pitch_x, 0.0), (gm.pitch_x / 2, gm.pitch_y), (-gm.pitch_x / 2, gm.pitch_y))
    seen, ddx_pix, ddy_pix = [], [], []
    for i, u in enumerate(offs):
        for j, v in enumerate(offs):
            ly, lx = u * opt.steps[0], v * opt.steps[1]
            in_cell = all(abs(lx * ax + ly * ay) <= (ax * ax + ay * ay) / 2 for ax, ay in nbrs)
            in_stop = math.hypot(lx, ly) * opt.pix <= opt.mi_radius
            if in_cell and in_stop:
                ddy, ddx = opt.view_offset_raw(u, v)
                seen.append(i * n + j)
                ddx_pix.append(ddx * opt.pix)
                ddy_pix.append(ddy * opt.pix)
    if seen:
        lit = np.empty((len(seen),) + opt.decoded_shape, np.float32)
        stop_weight(np.array(ddx_pix), np.array(ddy_pix), np.ascontiguousarray(mx * (1 - opt.g)),
                    np.ascontiguousarray(my * (1 - opt.g)), opt.mla_sensor ** 2, lit)
        out[seen] = lit
    return out.reshape((n, n) + opt.decoded_shape)


def object_roi(opt: Optics, plane: Plane, *, margin: int = ROI_MARGIN) -> list[int] | None:
    """``[y0, y1, x0, x1]`` of a plane's rectangle in the decoded centre view, shrunk by ``margin``.

    ``None`` when the object is not in view (or thinner than ``2·margin + 1`` pixels).
    """
    if plane.pose is not None or any(opt.camera.distortion):
        return _projected_roi(opt, plane, margin=margin)
    x0, x1, y0, y1 = plane.rect
    ry, rx = opt.world_to_raw(np.array([x0, x1, x0, x1]), np.array([y0, y0, y1, y1]), plane.distance)
    dy, dx = opt.raw_to_decoded(ry, rx)
    ny, nx = opt.decoded_shape
    a0, a1 = max(0, math.ceil(dy.min()) + margin), min(ny, math.floor(dy.max()) + 1 - margin)
    b0, b1 = max(0, math.ceil(dx.min()) + margin), min(nx, math.floor(dx.max()) + 1 - margin)
    return [int(a0), int(a1), int(b0), int(b1)] if a1 > a0 and b1 > b0 else None


def _projected_roi(opt: Optics, plane: Plane, *, margin: int) -> list[int] | None:
    """The bounding box of a (posed / distorted) plane's outline through the central view's pinhole."""
    from lfgraph_plugins.synthetic_camera.pinhole import central_pinhole
    from lfgraph_plugins.synthetic_camera.poses import PlanePose

    x0, x1, y0, y1 = plane.rect
    pose = plane.pose or PlanePose(np.eye(3), np.array([(x0 + x1) / 2, (y0 + y1) / 2, plane.distance]))
    t = np.linspace(-0.5, 0.5, 9)
    edge = np.concatenate([np.column_stack([t, np.full(9, s)]) for s in (-0.5, 0.5)]
                          + [np.column_stack([np.full(9, s), t]) for s in (-0.5, 0.5)])
    pts = pose.to_lens(edge * np.array([x1 - x0, y1 - y0]))
    xy = central_pinhole(opt).project(pts)
    ny, nx = opt.decoded_shape
    a0, a1 = max(0, math.ceil(xy[:, 1].min()) + margin), min(ny, math.floor(xy[:, 1].max()) + 1 - margin)
    b0, b1 = max(0, math.ceil(xy[:, 0].min()) + margin), min(nx, math.floor(xy[:, 0].max()) + 1 - margin)
    return [int(a0), int(a1), int(b0), int(b1)] if a1 > a0 and b1 > b0 else None


def decoded_rois(camera: CameraParams, scene: SceneParams, grid: GridModel, *,
                 margin: int = ROI_MARGIN) -> dict[str, list[int]]:
    """The objects' ROIs ``{name: [y0, y1, x0, x1]}`` in the views decoded on ``grid``.

    Use it when a decoder estimated its own grid (its lenslet (0, 0) may be another lenslet than
    the camera's, which shifts the decoded pixels): see :func:`for_grid`.
    """
    opt = optics(camera)
    planes = resolve_scene(camera, scene, opt)
    opt = for_grid(opt, grid)
    rois = {p.name: object_roi(opt, p, margin=margin) for p in planes if p.rect is not None}
    return {k: v for k, v in rois.items() if v is not None}


def ground_truth(camera: CameraParams, scene: SceneParams, *, planes: list[Plane] | None = None) -> dict:
    """The JSON-serialisable ground truth of a capture.

    Returns
    -------
    dict
        ``objects`` ``{name: {distance_m, alpha, alpha_u, alpha_v, kappa, image_distance_m, roi,
        feature_m, texture}}`` (nearest first), ``background`` (same keys but ``roi``), ``rois``
        ``{name: [y0, y1, x0, x1]}`` in decoded-view pixels, ``camera`` (all parameters),
        ``optics`` (derived geometry, lenslet grid, decode sampling), ``light_field_shape``,
        ``central_view`` (the central view's pinhole model, :mod:`.pinhole`: fx, fy, cx, cy,
        k1, k2, projection centre, FOV), per posed object ``pose`` (calibration frame; a
        checkerboard's OpenCV board pose) and the α formula and convention.
    """
    from lfgraph_plugins.synthetic_camera.pinhole import central_pinhole, plane_truth
    from lfgraph_plugins.synthetic_camera.poses import PlanePose

    opt = optics(camera)
    planes = resolve_scene(camera, scene, opt) if planes is None else planes
    pin = central_pinhole(opt)
    objects, rois, background = {}, {}, None
    for pl in planes:
        au, av = opt.alpha(pl.distance)
        entry = {"distance_m": pl.distance, "alpha": (au + av) / 2, "alpha_u": au, "alpha_v": av,
                 "kappa": opt.kappa(pl.distance), "image_distance_m": opt.image_distance(pl.distance),
                 "feature_m": pl.feature, "texture": pl.spec.model_dump(mode="json")}
        if pl.rect is None:
            background = entry
            continue
        entry["rect_m"] = list(pl.rect)
        entry["roi"] = object_roi(opt, pl)
        size = (pl.rect[1] - pl.rect[0], pl.rect[3] - pl.rect[2])
        pose = pl.pose or PlanePose(np.eye(3), np.array([(pl.rect[0] + pl.rect[1]) / 2, (pl.rect[2] + pl.rect[3]) / 2,
                                                         pl.distance]))
        entry["pose"] = plane_truth(pin, pose, spec=pl.spec, size=size)
        if pl.pose is not None:
            entry["alpha_note"] = "alpha, kappa, distance_m: at the object's centre (a tilted plane spans a range)"
        objects[pl.name] = entry
        if entry["roi"] is not None:
            rois[pl.name] = entry["roi"]
    n = camera.decode.n_views
    return {
        "objects": objects, "background": background, "rois": rois,
        "camera": camera.model_dump(mode="json"), "optics": opt.summary(),
        "light_field_shape": [n, n, *opt.decoded_shape, 3],
        "central_view": pin.to_attrs(),
        "alpha_formula": ALPHA_FORMULA,
        "alpha_convention": ("lfgraph.model: refocus samples view (u, v) at (y + alpha*u, x + alpha*v); "
                             "u = view row (micro-image rows top to bottom), v = view column; "
                             "nearer than the focus distance gives alpha < 0"),
    }
