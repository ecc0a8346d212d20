"""Compiled (numba) kernels of the synthetic camera: ray shading and the sensor integration
(the sensor's exposure and digitisation: :mod:`.sensor_kernels`; the ideal views:
:mod:`.ideal_kernels`).

One implementation of each step, used by the full-sensor render (:mod:`.render`) and by the
ideal light field (:mod:`.ideal`, through :func:`.scene.shade`):

* :func:`ray_hit_planar` / :func:`ray_hit_general` — the nearest plane a ray (lenslet centre
  ``c``, offset ``δ``, metres) meets and where (scene metres); :func:`texture_sample` —
  bilinear texture lookup;
* :func:`shade_rays` — radiance of many rays;
* :func:`render_band` — per sensor pixel: its ``n_s × n_s`` sub-samples, the nearest
  micro-image centre, the stop test, the ``cos⁴θ`` weight and the radiance of the ray, summed
  into the white-image and scene irradiance (a band of sensor rows; no frame-sized temporaries).

The kernels are serial ``nogil`` functions of a range of rows: the callers run bands of rows on
a thread pool (:mod:`.bands`), which reports progress per band and compiles several times
faster than ``prange`` loops (no parfor pipeline). Each kernel that traces rays comes in a
planar variant and a ``_general`` one (posed planes, lens distortion), built from one inline
body that takes the ``ray_hit_*`` function; the caller picks by :func:`is_general`, so a
fronto-parallel scene — the demo's — never compiles the general path.

The arithmetic is that of the earlier numpy formulation, operation for operation, in the same
precision (float32 geometry; float64 bilinear weights; sub-sample sums in numpy's order:
sequential below 8 terms, 8 pairwise accumulators from 8 on), so the raw and white images are
bit-identical to it (``tests/plugins/synthetic_camera/test_synthetic_camera.py`` pins their hashes). Keep it
so when extending: every constant is a float32 argument (a bare ``1.0`` would promote the
expression to float64), and no ``fastmath`` (it would fuse multiply-adds).

Extending the camera (object poses, lens distortion, camera yaw) means extending
:func:`ray_hit_general` (plane intersection) or :func:`subsample_ray` (the ray of a sensor point): the
render and the ideal light field both go through them.

The scene is packed by :func:`.scene.pack_scene` into flat arrays: per plane ``(P_Z, B_Z)``,
``has_rect`` and ``rect = (x0, x1, y0, y1)``, texture origin / texel, all texture rasters
concatenated in ``tex_data`` (plane ``k``'s ``(3, h, w)`` raster from ``tex_off[k]``), then
``posed``, ``pose`` (float64 ``(n, 14)``), ``zmin`` and the camera's ``lens`` vector
(:func:`ray_hit_general`).
"""

from __future__ import annotations

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(inline="always", **_JIT)
def texture_sample(tex_data, off, h, w, x0, y0, texel, xw, yw, ch):
    """Bilinear sample (float64) of channel ``ch`` of a texture at scene ``(xw, yw)`` (float32)."""
    half = np.float32(0.5)
    fx = (xw - x0) / texel - half
    fy = (yw - y0) / texel - half
    fx = min(max(fx, np.float32(0)), np.float32(w - 1))
    fy = min(max(fy, np.float32(0)), np.float32(h - 1))
    ix = min(np.int32(fx), w - 2) if w > 1 else 0
    iy = min(np.int32(fy), h - 2) if h > 1 else 0
    ax = np.float64(fx) - np.float64(ix)
    ay = np.float64(fy) - np.float64(iy)
    dx = 1 if w > 1 else 0
    dy = w if h > 1 else 0
    b = off + ch * (h * w) + iy * w + ix
    top = np.float64(tex_data[b]) * (1.0 - ax) + np.float64(tex_data[b + dx]) * ax
    bot = np.float64(tex_data[b + dy]) * (1.0 - ax) + np.float64(tex_data[b + dy + dx]) * ax
    return top * (1.0 - ay) + bot * ay


@numba.njit(inline="always", **_JIT)
def ray_hit_planar(p, b, has_rect, rect, posed, pose, zmin, lens, cx, cy, dx, dy, skip):
    """``(k, xw, yw)``: the nearest plane the ray meets, and where (texture coordinates); ``k = −1`` if none.

    For scenes of fronto-parallel planes seen without lens distortion (``lens[0] == 0``; the
    arguments ``posed … lens`` are unused). The ray through lenslet centre ``c`` with offset
    ``δ`` meets the plane at distance ``Z`` at scene ``B_Z·δ − P_Z·c`` (see :mod:`.optics`);
    planes are ordered nearest first; planes with ``skip[k]`` set are ignored (they cannot be
    hit by these rays). Float32, bit for bit the original formulation. Otherwise
    :func:`ray_hit_general` (same arguments); each kernel comes in both variants and the caller
    picks one for the scene (:func:`is_general`), so a scene compiles and runs only the code it
    needs — one ``if`` between the two inside the loop would slow the planar rays ≈ 5× (the
    general branch's array arguments keep their reference counting in the hot loop).
    """
    for k in range(p.shape[0]):
        if skip[k]:
            continue
        xw = b[k] * dx - p[k] * cx
        yw = b[k] * dy - p[k] * cy
        if not has_rect[k]:
            return k, xw, yw
        if xw >= rect[k, 0] and xw <= rect[k, 1] and yw >= rect[k, 2] and yw <= rect[k, 3]:
            return k, xw, yw
    return -1, np.float32(0), np.float32(0)


def is_general(lens) -> bool:
    """Whether a packed scene needs :func:`ray_hit_general` (posed planes or lens distortion)."""
    return bool(lens[0] != 0)


@numba.njit(inline="always", **_JIT)
def ray_hit_general(p, b, has_rect, rect, posed, pose, zmin, lens, cx, cy, dx, dy, skip):
    """The nearest hit (float64) with posed planes and the main lens' radial distortion.

    The object-space ray is ``X(Z) = X0 + Z·S`` (lens frame), ``X0 = (L_M/L_m)·δ − c``,
    ``S = ((1 − L_M/f)/L_m)·δ + c/f`` (``lens[3:6]``). With distortion ``(k1, k2) = lens[1:3]``
    the ray turns about its point on the stop plane ``Z = s = lens[6]``: ``S ← S·r_u/r_d``,
    ``r_d = |S|`` (see :mod:`.pinhole`). A plane ``k`` is fronto-parallel at ``Z = zmin[k]``
    unless ``posed[k]``: then ``pose[k] = (R row-major (9), centre (3), texture centre (2))``,
    the hit's local coordinates are ``(a, b) = (R[:, 0], R[:, 1])·(X − C)`` and its texture
    coordinates ``texture centre + (a, b)``. Planes are sorted by ``zmin`` (the nearest depth
    they reach): the search stops at the first plane that cannot be nearer than the hit found.
    """
    x0x = lens[3] * dx - cx
    x0y = lens[3] * dy - cy
    sx = lens[4] * dx + lens[5] * cx
    sy = lens[4] * dy + lens[5] * cy
    k1, k2 = lens[1], lens[2]
    if k1 != 0.0 or k2 != 0.0:
        s = lens[6]
        qx, qy = x0x + s * sx, x0y + s * sy
        rd = np.sqrt(sx * sx + sy * sy)
        if rd > 0.0:
            r = rd
            for _ in range(12):
                r2 = r * r
                g = r * (1.0 + k1 * r2 + k2 * r2 * r2) - rd
                r = r - g / (1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2)
            sx, sy = sx * r / rd, sy * r / rd
        x0x, x0y = qx - s * sx, qy - s * sy
    best = np.inf
    hit = -1
    hx, hy = 0.0, 0.0
    for k in range(zmin.shape[0]):
        if skip[k]:
            continue
        if zmin[k] >= best:
            break
        if not posed[k]:
            z = zmin[k]
            xw = x0x + z * sx
            yw = x0y + z * sy
        else:
            q = pose[k]
            nx_, ny_, nz_ = q[2], q[5], q[8]
            denom = nx_ * sx + ny_ * sy + nz_
            if abs(denom) < 1e-12:
                continue
            z = (nx_ * (q[9] - x0x) + ny_ * (q[10] - x0y) + nz_ * q[11]) / denom
            if z <= 0.0 or z >= best:
                continue
            ex, ey, ez = x0x + z * sx - q[9], x0y + z * sy - q[10], z - q[11]
            xw = q[12] + q[0] * ex + q[3] * ey + q[6] * ez
            yw = q[13] + q[1] * ex + q[4] * ey + q[7] * ez
        if has_rect[k] and not (xw >= rect[k, 0] and xw <= rect[k, 1] and yw >= rect[k, 2] and yw <= rect[k, 3]):
            continue
        best, hit, hx, hy = z, k, xw, yw
    return hit, np.float32(hx), np.float32(hy)


@numba.njit(inline="always", **_JIT)
def shade_one(hit, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
              posed, pose, zmin, lens, cx, cy, dx, dy, ch, skip):
    """Radiance (float64) of one ray in channel ``ch``; 0 when it meets no plane (``hit``: a ``ray_hit_*``)."""
    k, xw, yw = hit(p, b, has_rect, rect, posed, pose, zmin, lens, cx, cy, dx, dy, skip)
    if k < 0:
        return 0.0
    return texture_sample(tex_data, tex_off[k], tex_h[k], tex_w[k], tex_x0[k], tex_y0[k], tex_texel[k],
                          xw, yw, ch)


@numba.njit(inline="always", **_JIT)
def _shade_rays(hit, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                posed, pose, zmin, lens, cx, cy, dx, dy, channel, out):
    n = cx.shape[0]
    rgb = channel.shape[0] == 0
    skip = np.zeros(p.shape[0], np.bool_)
    for i in range(n):
        k, xw, yw = hit(p, b, has_rect, rect, posed, pose, zmin, lens, cx[i], cy[i], dx[i], dy[i], skip)
        if k < 0:
            if rgb:
                for c in range(3):
                    out[i, c] = 0
            else:
                out[i, 0] = 0
            continue
        if rgb:
            for c in range(3):
                out[i, c] = texture_sample(tex_data, tex_off[k], tex_h[k], tex_w[k], tex_x0[k], tex_y0[k],
                                           tex_texel[k], xw, yw, c)
        else:
            out[i, 0] = texture_sample(tex_data, tex_off[k], tex_h[k], tex_w[k], tex_x0[k], tex_y0[k],
                                       tex_texel[k], xw, yw, channel[i])


@numba.njit(**_JIT)
def shade_rays(p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
               posed, pose, zmin, lens, cx, cy, dx, dy, channel, out):
    """Radiance of rays into ``out``: ``(n,)`` for a channel per ray, ``(n, 3)`` RGB when ``channel`` is empty.

    Planar scenes (:func:`ray_hit_planar`); :func:`shade_rays_general` otherwise.
    """
    _shade_rays(ray_hit_planar, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                posed, pose, zmin, lens, cx, cy, dx, dy, channel, out)


@numba.njit(**_JIT)
def shade_rays_general(p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                       posed, pose, zmin, lens, cx, cy, dx, dy, channel, out):
    """:func:`shade_rays` with :func:`ray_hit_general`."""
    _shade_rays(ray_hit_general, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                posed, pose, zmin, lens, cx, cy, dx, dy, channel, out)


@numba.njit(inline="always", **_JIT)
def numpy_order_sum(vals, n):
    """``vals[:n].sum()`` in float32 exactly as numpy's reduction orders it (n ≤ 16)."""
    if n < 8:
        s = vals[0]
        for i in range(1, n):
            s = s + vals[i]
        return s
    r0, r1, r2, r3 = vals[0], vals[1], vals[2], vals[3]
    r4, r5, r6, r7 = vals[4], vals[5], vals[6], vals[7]
    i = 8
    while i + 8 <= n:
        r0, r1, r2, r3 = r0 + vals[i], r1 + vals[i + 1], r2 + vals[i + 2], r3 + vals[i + 3]
        r4, r5, r6, r7 = r4 + vals[i + 4], r5 + vals[i + 5], r6 + vals[i + 6], r7 + vals[i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s = s + vals[i]
        i += 1
    return s


@numba.njit(inline="always", **_JIT)
def subsample_ray(y, x, geo):
    """The ray of the sensor point ``(y, x)`` (raw px, float32).

    Returns ``(weight, cx, cy, dx, dy)``: the ``cos⁴θ`` weight (0 outside the stop image of
    its nearest micro-image), the lenslet centre ``c = g·m`` and the offset ``δ`` (metres).
    ``geo`` is the float32 vector of :func:`.render.geometry_vector`.
    """
    cos, sin, off_y, off_x = geo[0], geo[1], geo[2], geo[3]
    px_, py_, hs, rad2 = geo[4], geo[5], geo[6], geo[7]
    pix, g, pp_y, pp_x = geo[8], geo[9], geo[10], geo[11]
    lm2, one = geo[12], geo[13]
    gy = y - off_y
    gx = x - off_x
    lx = cos * gx + sin * gy
    ly = cos * gy - sin * gx
    # nearest lattice point: it is in one of the two rows bracketing ly
    ra = np.int32(np.floor(ly / py_))
    best = np.float32(0)
    dlx = np.float32(0)
    dly = np.float32(0)
    for t in range(2):
        r = ra + t
        shift = hs if (r & 1) == 1 else np.float32(0)  # r % 2 == 1, negative r too
        c = np.rint(lx / px_ - shift)
        ex = lx - (c + shift) * px_
        ey = ly - np.float32(r) * py_
        d2 = ex * ex + ey * ey
        closer = t == 0 or d2 < best
        best = d2 if closer else best
        dlx = ex if closer else dlx
        dly = ey if closer else dly
    ddx = cos * dlx - sin * dly  # δ_rel in raw (x, y) pixels
    ddy = sin * dlx + cos * dly
    mx = (x - ddx - pp_x) * pix
    my = (y - ddy - pp_y) * pix
    one_g = one - g
    dx = ddx * pix + mx * one_g
    dy = ddy * pix + my * one_g
    tan2 = (dx * dx + dy * dy) / lm2
    q = one + tan2
    weight = one / (q * q)
    weight = weight if best <= rad2 else np.float32(0)
    return weight, g * mx, g * my, dx, dy


@numba.njit(**_JIT)  # a call per row, not inlined: ≈ 0.5 s less compilation, same speed
def _row_rays(row, width, sub, geo, wv, cxv, cyv, dxv, dyv):
    """:func:`subsample_ray` of every sub-sample of sensor row ``row`` into ``(n_s², width)`` buffers.

    One loop per sub-sample position, along the row, without calls: LLVM vectorises it.
    """
    n_s = sub.shape[0]
    for a in range(n_s):
        y = np.float32(row) + sub[a]
        for bb in range(n_s):
            k = a * n_s + bb
            for col in range(width):
                x = np.float32(col) + sub[bb]
                wgt, cx, cy, dx, dy = subsample_ray(y, x, geo)
                wv[k, col] = wgt
                cxv[k, col] = cx
                cyv[k, col] = cy
                dxv[k, col] = dx
                dyv[k, col] = dy


@numba.njit(inline="always", **_JIT)
def _render_band(hit, r0, n_rows, width, sub, geo, chan_sites, skip, shade_scene,
                 p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                 posed, pose, zmin, lens, e_scene, e_white):
    n_s = sub.shape[0]
    n = n_s * n_s
    norm = np.float32(1.0 / n)
    wv = np.empty((n, width), np.float32)
    cxv = np.empty((n, width), np.float32)
    cyv = np.empty((n, width), np.float32)
    dxv = np.empty((n, width), np.float32)
    dyv = np.empty((n, width), np.float32)
    vals = np.empty(n, np.float32)
    for i in range(n_rows):
        row = r0 + i
        _row_rays(row, width, sub, geo, wv, cxv, cyv, dxv, dyv)
        for col in range(width):
            for k in range(n):
                vals[k] = wv[k, col]
            e_white[i, col] = numpy_order_sum(vals, n) * norm
        if not shade_scene:
            continue
        for col in range(width):
            ch = chan_sites[row % 2, col % 2]
            for k in range(n):
                wgt = wv[k, col]
                rad = np.float32(0)
                if wgt > 0:
                    rad = np.float32(shade_one(hit, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0,
                                               tex_texel, tex_data, posed, pose, zmin, lens, cxv[k, col],
                                               cyv[k, col], dxv[k, col], dyv[k, col], ch, skip[i]))
                vals[k] = rad * wgt
            e_scene[i, col] = numpy_order_sum(vals, n) * norm


@numba.njit(**_JIT)
def render_band(r0, n_rows, width, sub, geo, chan_sites, skip, shade_scene,
                p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                posed, pose, zmin, lens, e_scene, e_white):
    """Irradiance of sensor rows ``r0 … r0 + n_rows − 1`` into ``e_scene`` / ``e_white`` (float32).

    ``sub`` are the sub-sample offsets, ``chan_sites`` the ``(2, 2)`` Bayer colour index,
    ``skip[i, k]`` marks the planes row ``i``'s band cannot see (skipped, as the numpy version
    did). ``shade_scene`` False fills ``e_white`` only. Planar scenes; :func:`render_band_general`
    otherwise. Serial (``nogil``): the caller runs bands of rows on a thread pool
    (:func:`.render.render_irradiance`).
    """
    _render_band(ray_hit_planar, r0, n_rows, width, sub, geo, chan_sites, skip, shade_scene, p, b, has_rect, rect,
                 tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data, posed, pose, zmin, lens, e_scene, e_white)


@numba.njit(**_JIT)
def render_band_general(r0, n_rows, width, sub, geo, chan_sites, skip, shade_scene,
                        p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                        posed, pose, zmin, lens, e_scene, e_white):
    """:func:`render_band` with :func:`ray_hit_general`."""
    _render_band(ray_hit_general, r0, n_rows, width, sub, geo, chan_sites, skip, shade_scene, p, b, has_rect, rect,
                 tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data, posed, pose, zmin, lens, e_scene, e_white)
