"""Compiled (numba) kernels of the synthetic camera's ideal light field: the radiance of each
decoded view pixel's ray (split from :mod:`.kernels`, whose ray tests and texture lookup they use)."""

from __future__ import annotations

import numba
import numpy as np

from lfgraph_plugins.synthetic_camera.kernels import _JIT, ray_hit_general, ray_hit_planar, texture_sample


@numba.njit(inline="always", **_JIT)
def _ideal_views(hit, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                 posed, pose, zmin, lens, cx, cy, ddx_pix, ddy_pix, mx_tail, my_tail, view_i, view_j, t0, t1, out):
    ny, nx = cx.shape
    skip = np.zeros(p.shape[0], np.bool_)
    for t in range(t0, t1):
        k, y = t // ny, t % ny
        i, j = view_i[k], view_j[k]
        for x in range(nx):
            dx = np.float32(ddx_pix[k] + mx_tail[y, x])
            dy = np.float32(ddy_pix[k] + my_tail[y, x])
            h, xw, yw = hit(p, b, has_rect, rect, posed, pose, zmin, lens, cx[y, x], cy[y, x], dx, dy, skip)
            for c in range(3):
                if h < 0:
                    out[i, j, y, x, c] = 0
                else:
                    out[i, j, y, x, c] = texture_sample(tex_data, tex_off[h], tex_h[h], tex_w[h], tex_x0[h],
                                                        tex_y0[h], tex_texel[h], xw, yw, c)


@numba.njit(**_JIT)
def ideal_views(p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                posed, pose, zmin, lens, cx, cy, ddx_pix, ddy_pix, mx_tail, my_tail, view_i, view_j, t0, t1, out):
    """RGB radiance of views ``(view_i[k], view_j[k])`` into ``out[i, j, y, x, :]``, image rows ``t0 … t1 − 1``.

    Row ``t`` is row ``t % ny`` of view ``t // ny``. The ray of decoded pixel ``(y, x)`` in view
    ``k`` has lenslet centre ``(cx, cy)[y, x]`` (float32) and offset
    ``δ = float32(ddx_pix[k] + mx_tail[y, x])`` (likewise ``y``). Serial (``nogil``): the caller
    runs bands of rows on a thread pool (:func:`.ideal.ideal_light_field`). Planar scenes;
    :func:`ideal_views_general` otherwise.
    """
    _ideal_views(ray_hit_planar, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                 posed, pose, zmin, lens, cx, cy, ddx_pix, ddy_pix, mx_tail, my_tail, view_i, view_j, t0, t1, out)


@numba.njit(**_JIT)
def ideal_views_general(p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                        posed, pose, zmin, lens, cx, cy, ddx_pix, ddy_pix, mx_tail, my_tail, view_i, view_j, t0, t1, out):
    """:func:`ideal_views` with :func:`ray_hit_general`."""
    _ideal_views(ray_hit_general, p, b, has_rect, rect, tex_off, tex_h, tex_w, tex_x0, tex_y0, tex_texel, tex_data,
                 posed, pose, zmin, lens, cx, cy, ddx_pix, ddy_pix, mx_tail, my_tail, view_i, view_j, t0, t1, out)
