"""Kernel: a per-view ray tracer for light fields with exact per-pixel disparity.

Camera array (the HCI 4D layout)
--------------------------------
Camera space: ``X`` right, ``Y`` down, ``Z`` forward (image ``x`` ↔ ``X``, ``y`` ↔ ``Y``). View
``(u, v)`` (``u`` the view row, ``v`` the column, offsets as in :mod:`lfgraph.model`) is a
pinhole at ``(b·v, b·u, 0)``, focal length ``f`` pixels, its principal point shifted by
``f·b·(u, v)/Z0`` so that the plane ``Z = Z0`` has no disparity (HCI's shifted sensors). A point
at depth ``Z`` seen at ``(y, x)`` in the centre view is then seen at ``(y + α·u, x + α·v)`` in
view ``(u, v)`` with

    α = f · b · (1/Z0 − 1/Z)

exactly (lfgraph's α convention: lower α = nearer). :func:`alpha_of_depth` is that formula; the
truth map is the centre view's first hit per pixel centre put through it — geometry only, no
estimate.

Scene
-----
Quads (``p0 + s·e1 + t·e2``, ``s, t ∈ [0, 1]``, ``e1 ⟂ e2``; a large quad is a wall or floor) and
spheres, each with a material: a base colour modulated by a **solid** band-limited texture (a sum
of cosines of the 3-D hit point, so every view sees the same surface pattern), Lambertian
shading under a directional light with cast shadows and ambient light, and optionally a
**glossy** part: a mirror reflection of the scene (one bounce) mixed in with weight
``reflect`` and a Phong highlight — both view-dependent, so they break photo-consistency as a
glossy floor does. Each pixel is the mean of ``ss × ss`` stratified rays (anti-aliasing).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numba
import numpy as np

from lfgraph.model import view_offsets

#: Bump when the rendered pixels of a given scene change (caches key on it and the scene).
RENDER_VERSION = 1
QUAD_FIELDS = 18  # p0, e1, e2, unit normal, e1/|e1|², e2/|e2|²
MAT_FIELDS = 7  # r, g, b, texture amplitude, reflect, specular, shininess


@numba.njit(cache=True, fastmath=True, inline="always")
def _first_hit(o, d, quads, spheres, tmin):
    best = np.inf
    kind = -1
    idx = -1
    for q in range(quads.shape[0]):
        den = quads[q, 9] * d[0] + quads[q, 10] * d[1] + quads[q, 11] * d[2]
        if abs(den) < 1e-12:
            continue
        t = (quads[q, 9] * (quads[q, 0] - o[0]) + quads[q, 10] * (quads[q, 1] - o[1])
             + quads[q, 11] * (quads[q, 2] - o[2])) / den
        if t <= tmin or t >= best:
            continue
        px = o[0] + t * d[0] - quads[q, 0]
        py = o[1] + t * d[1] - quads[q, 1]
        pz = o[2] + t * d[2] - quads[q, 2]
        s = px * quads[q, 12] + py * quads[q, 13] + pz * quads[q, 14]
        r = px * quads[q, 15] + py * quads[q, 16] + pz * quads[q, 17]
        if 0.0 <= s <= 1.0 and 0.0 <= r <= 1.0:
            best = t
            kind = 0
            idx = q
    for k in range(spheres.shape[0]):
        ox = o[0] - spheres[k, 0]
        oy = o[1] - spheres[k, 1]
        oz = o[2] - spheres[k, 2]
        a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        hb = ox * d[0] + oy * d[1] + oz * d[2]
        c = ox * ox + oy * oy + oz * oz - spheres[k, 3] * spheres[k, 3]
        disc = hb * hb - a * c
        if disc < 0:
            continue
        sq = np.sqrt(disc)
        t = (-hb - sq) / a
        if t <= tmin:
            t = (-hb + sq) / a
        if tmin < t < best:
            best = t
            kind = 1
            idx = k
    return best, kind, idx


@numba.njit(cache=True, fastmath=True, inline="always")
def _normal(p, d, kind, idx, quads, spheres, n):
    if kind == 0:
        n[0], n[1], n[2] = quads[idx, 9], quads[idx, 10], quads[idx, 11]
    else:
        r = spheres[idx, 3]
        n[0] = (p[0] - spheres[idx, 0]) / r
        n[1] = (p[1] - spheres[idx, 1]) / r
        n[2] = (p[2] - spheres[idx, 2]) / r
    if n[0] * d[0] + n[1] * d[1] + n[2] * d[2] > 0:  # two-sided: face the ray
        n[0], n[1], n[2] = -n[0], -n[1], -n[2]


@numba.njit(cache=True, fastmath=True)
def _local(o, d, tab, out, p, n, q):
    """Diffuse colour seen along ray ``o + t·d`` into ``out`` (3,); hit point / normal into
    ``p`` / ``n`` (``q``: scratch; ``tab``: the scene tables, :func:`_tables`). Returns the
    material hit (−1: the sky)."""
    quads, spheres, prim_mat, mats, waves, light, shading = tab
    t, kind, idx = _first_hit(o, d, quads, spheres, 1e-6)
    if kind < 0:
        out[0], out[1], out[2] = shading[1], shading[1], shading[1]
        return -1
    for c in range(3):
        p[c] = o[c] + t * d[c]
    _normal(p, d, kind, idx, quads, spheres, n)
    m = prim_mat[kind, idx]
    s = 0.0
    for w in range(waves.shape[1]):
        s += np.cos(waves[m, w, 0] * p[0] + waves[m, w, 1] * p[1] + waves[m, w, 2] * p[2] + waves[m, w, 3])
    s *= np.sqrt(2.0 / waves.shape[1])
    lam = n[0] * light[0] + n[1] * light[1] + n[2] * light[2]
    if lam > 0:  # shadow ray towards the light
        for c in range(3):
            q[c] = p[c] + 1e-4 * n[c]
        _, sk, _ = _first_hit(q, light, quads, spheres, 1e-6)
        if sk >= 0:
            lam = 0.0
    lit = shading[0] + (1 - shading[0]) * max(lam, 0.0)
    for c in range(3):
        out[c] = max(mats[m, c] * (1 + mats[m, 3] * s), 0.0) * lit
    return m


@numba.njit(cache=True, fastmath=True)
def _shade(o, d, tab, out, w):
    """Colour seen along ray ``o + t·d`` with one mirror bounce on glossy materials (``w``:
    ``(7, 3)`` scratch)."""
    mats, light = tab[3], tab[5]
    p, n, q, r, refl, p2, n2 = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    m = _local(o, d, tab, out, p, n, q)
    if m < 0 or mats[m, 4] <= 0:
        return
    k = mats[m, 4]
    dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
    for c in range(3):
        r[c] = d[c] - 2 * dn * n[c]
    rn = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    for c in range(3):
        r[c] /= rn
        q[c] = p[c] + 1e-4 * n[c]
    _local(q, r, tab, refl, p2, n2, p)
    hl = mats[m, 5] * max(r[0] * light[0] + r[1] * light[1] + r[2] * light[2], 0.0) ** mats[m, 6]
    for c in range(3):
        out[c] = (1 - k) * out[c] + k * refl[c] + hl


@numba.njit(cache=True, parallel=True, fastmath=True)
def _render_view(cam, shift, f, centre, ss, tab, out):
    ny, nx = out.shape[:2]
    for y in numba.prange(ny):
        o = np.empty(3)
        d = np.empty(3)
        col = np.empty(3)
        w = np.empty((7, 3))
        for x in range(nx):
            acc0 = 0.0
            acc1 = 0.0
            acc2 = 0.0
            for sy in range(ss):
                for sx in range(ss):
                    o[0], o[1], o[2] = cam[0], cam[1], 0.0
                    d[0] = (x + (sx + 0.5) / ss - 0.5 - centre[1] - shift[1]) / f
                    d[1] = (y + (sy + 0.5) / ss - 0.5 - centre[0] - shift[0]) / f
                    d[2] = 1.0
                    _shade(o, d, tab, col, w)
                    acc0 += col[0]
                    acc1 += col[1]
                    acc2 += col[2]
            out[y, x, 0] = acc0 / (ss * ss)
            out[y, x, 1] = acc1 / (ss * ss)
            out[y, x, 2] = acc2 / (ss * ss)


@numba.njit(cache=True, parallel=True, fastmath=True)
def _centre_depth(f, centre, quads, spheres, prim_mat, out, material):
    ny, nx = out.shape
    for y in numba.prange(ny):
        o = np.zeros(3)
        d = np.empty(3)
        for x in range(nx):
            d[0] = (x - centre[1]) / f
            d[1] = (y - centre[0]) / f
            d[2] = 1.0
            t, kind, idx = _first_hit(o, d, quads, spheres, 1e-6)
            out[y, x] = t  # d has unit Z: t is the depth Z
            material[y, x] = prim_mat[kind, idx] if kind >= 0 else -1


@dataclass(frozen=True)
class Material:
    """A surface: base colour, solid texture, glossiness.

    Attributes
    ----------
    color : (r, g, b)
        Albedo in [0, 1].
    texture : float
        Relative amplitude of the solid texture (std of the albedo factor; 0 = uniform).
    wavelengths : (lo, hi)
        Range of the texture's wavelengths in scene units (log-uniform).
    reflect : float
        Weight of the mirror reflection (0 = Lambertian only).
    specular, shininess : float
        Phong highlight of the reflected light direction (glossy materials only).
    """

    color: tuple[float, float, float]
    texture: float = 0.3
    wavelengths: tuple[float, float] = (0.05, 0.5)
    reflect: float = 0.0
    specular: float = 0.0
    shininess: float = 30.0


@dataclass(frozen=True)
class Quad:
    """Parallelogram ``p0 + s·e1 + t·e2`` (``s, t ∈ [0, 1]``, ``e1 ⟂ e2``)."""

    p0: tuple[float, float, float]
    e1: tuple[float, float, float]
    e2: tuple[float, float, float]
    material: str


@dataclass(frozen=True)
class Sphere:
    """Sphere of ``radius`` around ``centre``."""

    centre: tuple[float, float, float]
    radius: float
    material: str


@dataclass(frozen=True)
class ArrayCamera:
    """The camera array: ``views × views`` pinholes, focal ``f`` px, ``baseline`` per view step,
    zero disparity at depth ``focus_depth``, ``size = (ny, nx)`` pixels per view."""

    f: float = 700.0
    baseline: float = 0.0268
    focus_depth: float = 5.0
    size: tuple[int, int] = (512, 512)
    views: int = 9


@dataclass(frozen=True)
class RayScene:
    """Quads, spheres, named materials, a directional light (towards the light) and the camera."""

    name: str
    quads: tuple[Quad, ...]
    spheres: tuple[Sphere, ...]
    materials: dict[str, Material]
    light: tuple[float, float, float] = (-0.4, -0.8, -0.45)
    ambient: float = 0.35
    sky: float = 0.6
    camera: ArrayCamera = field(default_factory=ArrayCamera)


def alpha_of_depth(z: np.ndarray, camera: ArrayCamera) -> np.ndarray:
    """Return ``α = f·b·(1/Z0 − 1/Z)`` of depth ``z`` (module docstring)."""
    return camera.f * camera.baseline * (1.0 / camera.focus_depth - 1.0 / np.asarray(z, np.float64))


def _tables(scene: RayScene, n_waves: int):
    names = list(scene.materials)
    mats = np.zeros((len(names), MAT_FIELDS))
    waves = np.zeros((len(names), n_waves, 4))
    for i, name in enumerate(names):
        m = scene.materials[name]
        mats[i] = (*m.color, m.texture, m.reflect, m.specular, m.shininess)
        rng = np.random.default_rng(zlib.crc32(f"{scene.name}/{name}".encode()))
        dirs = rng.normal(size=(n_waves, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        lam = np.exp(rng.uniform(np.log(m.wavelengths[0]), np.log(m.wavelengths[1]), n_waves))
        waves[i, :, :3] = dirs * (2 * np.pi / lam[:, None])
        waves[i, :, 3] = rng.uniform(0, 2 * np.pi, n_waves)
    quads = np.zeros((len(scene.quads), QUAD_FIELDS))
    for i, q in enumerate(scene.quads):
        p0, e1, e2 = (np.asarray(a, float) for a in (q.p0, q.e1, q.e2))
        if abs(e1 @ e2) > 1e-9 * np.linalg.norm(e1) * np.linalg.norm(e2):
            raise ValueError(f"scene {scene.name!r}: quad {i} has non-perpendicular edges {q.e1}, {q.e2}")
        n = np.cross(e1, e2)
        quads[i] = (*p0, *e1, *e2, *(n / np.linalg.norm(n)), *(e1 / (e1 @ e1)), *(e2 / (e2 @ e2)))
    spheres = np.array([(*s.centre, s.radius) for s in scene.spheres], float).reshape(-1, 4)
    prim_mat = np.full((2, max(len(scene.quads), len(scene.spheres), 1)), -1, np.int64)
    for i, q in enumerate(scene.quads):
        prim_mat[0, i] = names.index(q.material)
    for i, s in enumerate(scene.spheres):
        prim_mat[1, i] = names.index(s.material)
    return quads, spheres, prim_mat, mats, waves


def _window(cam: ArrayCamera, crop) -> tuple[tuple[int, int], np.ndarray]:
    """``(shape, centre)`` of the rendered window: the whole view or ``crop = (y0, y1, x0, x1)``."""
    ny, nx = cam.size
    y0, y1, x0, x1 = (0, ny, 0, nx) if crop is None else (int(c) for c in crop)
    if not (0 <= y0 < y1 <= ny and 0 <= x0 < x1 <= nx):
        raise ValueError(f"crop {crop} is not a window of the {ny}×{nx} view")
    return (y1 - y0, x1 - x0), np.array([(ny - 1) / 2 - y0, (nx - 1) / 2 - x0])


def _centre_hits(scene: RayScene, crop) -> tuple[np.ndarray, np.ndarray]:
    """``(depth, material)`` of every centre-view pixel centre's first hit (material: index into
    ``list(scene.materials)``; raises where a pixel sees no surface)."""
    quads, spheres, prim_mat, *_ = _tables(scene, 1)
    shape, centre = _window(scene.camera, crop)
    depth = np.empty(shape, np.float64)
    material = np.empty(shape, np.int64)
    _centre_depth(float(scene.camera.f), centre, quads, spheres, prim_mat, depth, material)
    if not np.isfinite(depth).all():
        raise ValueError(f"scene {scene.name!r}: {int((~np.isfinite(depth)).sum())} centre-view pixels see no surface")
    return depth, material


def centre_alpha(scene: RayScene, *, crop=None) -> np.ndarray:
    """The exact α of every centre-view pixel centre (the truth map), float64 ``(y, x)``, of the
    whole view or of the window ``crop = (y0, y1, x0, x1)``."""
    return alpha_of_depth(_centre_hits(scene, crop)[0], scene.camera)


def centre_material(scene: RayScene, *, crop=None) -> np.ndarray:
    """The material each centre-view pixel centre sees first (the truth's region masks): int
    ``(y, x)`` indices into ``list(scene.materials)``, of the whole view or of ``crop``."""
    return _centre_hits(scene, crop)[1]


def render_light_field(scene: RayScene, *, ss: int = 2, noise: float = 0.5, n_waves: int = 16, seed: int = 0,
                       crop=None):
    """Ray-trace every view; return ``(lf, gt_alpha, u, v)``.

    Parameters
    ----------
    scene : RayScene
    ss : int, keyword-only
        Rays per pixel side (``ss²`` per pixel, stratified).
    noise : float, keyword-only
        Std of the Gaussian sensor noise in 8-bit levels, added before 8-bit quantisation.
    n_waves : int, keyword-only
        Cosines per solid texture.
    seed : int, keyword-only
        Noise seed.
    crop : (y0, y1, x0, x1), keyword-only
        Render only this window of every view (same camera, same pixels as the whole view's).

    Returns
    -------
    lf : numpy.ndarray
        float32 ``(u, v, y, x, 3)`` in [0, 1], quantised to 8 bits like the HCI PNGs.
    gt_alpha : numpy.ndarray
        float32 ``(y, x)``: :func:`centre_alpha`.
    u, v : numpy.ndarray
        View offsets (:func:`lfgraph.model.view_offsets`).
    """
    cam = scene.camera
    quads, spheres, prim_mat, mats, waves = _tables(scene, n_waves)
    light = np.asarray(scene.light, float)
    light /= np.linalg.norm(light)
    shading = np.array([scene.ambient, scene.sky])
    tab = (quads, spheres, prim_mat, mats, waves, light, shading)
    offs = view_offsets(cam.views)
    shape, centre = _window(cam, crop)
    rng = np.random.default_rng(seed)
    lf = np.empty((cam.views, cam.views, *shape, 3), np.float32)
    view = np.empty((*shape, 3), np.float64)
    fb = cam.f * cam.baseline
    for i, du in enumerate(offs):
        for j, dv in enumerate(offs):
            pos = np.array([cam.baseline * dv, cam.baseline * du])
            shift = np.array([fb * du / cam.focus_depth, fb * dv / cam.focus_depth])
            _render_view(pos, shift, float(cam.f), centre, int(ss), tab, view)
            levels = view * 255 + rng.normal(0, noise, view.shape) if noise > 0 else view * 255
            lf[i, j] = np.clip(np.round(levels), 0, 255) / 255
    return lf, centre_alpha(scene, crop=crop).astype(np.float32), offs, offs.copy()
