"""Kernel: the angular-consistency cost volume of a light field (occlusion-aware variance).

For every α of a grid and every pixel ``(y, x)`` of the centre view, each view ``(u, v)`` is
sampled where a point of disparity α would be seen, ``(y + α·u, x + α·v)`` (bilinear, replicated
borders: the α convention of :mod:`lfgraph.model`). Where α is the point's true disparity all
samples show the same scene point (Lambertian surface), so their variance is minimal: the
photo-consistency cue of multi-view stereo, which a light field offers beyond depth from focus.

Occlusions: at a depth edge part of the views see the occluder. Following the occlusion-aware
costs of Wang et al. (ICCV 2015) and the half-patch split used by many light-field depth
methods, the variance is computed separately over half sets of views — the views on one side of
a line through the centre view at angles 360°·h/``directions`` (4: left, right, top, bottom; 8
adds the four diagonal halves; the stage uses 16, every 22.5°; :func:`half_sets`) — and the
smallest is kept: at an occlusion edge of any orientation one half set sees (nearly) only the
occluded surface, the more closely the more orientations there are.

The cost is summed over the channels of what it is given. :func:`view_gradients` turns the views
into the two Sobel derivatives of their luma, the data the stage matches by default: a gradient
cost ignores what varies slowly across the image — shading, and the glossy floor's smooth
reflection — and weighs texture, so its minimum over α is sharper than the colour variance's
(HCI antinous BadPix0.07 14.3 → 6.7 % with the same windows, README). The kernel is one ``numba.prange`` loop over
``(α, row)`` tasks; each view row needs one y-interpolation and one x-interpolation with
weights that are constant per view and α.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

from lfgraph_plugins.depth.focus import luma


@numba.njit(cache=True, inline="always", fastmath=True)
def _sample_row(r0, r1, ix, wx, wy, out):
    """``out[x]`` = bilinear sample of rows ``r0``/``r1`` at ``x + ix + wx``, replicated borders."""
    nx = r0.shape[0]
    lo = min(max(0, -ix), nx)
    hi = max(min(nx, nx - 1 - ix), lo)
    w00 = (1 - wy) * (1 - wx)
    w01 = (1 - wy) * wx
    w10 = wy * (1 - wx)
    w11 = wy * wx
    for x in range(lo, hi):
        s = x + ix
        out[x] = w00 * r0[s] + w01 * r0[s + 1] + w10 * r1[s] + w11 * r1[s + 1]
    left = (1 - wy) * r0[0] + wy * r1[0]
    right = (1 - wy) * r0[nx - 1] + wy * r1[nx - 1]
    for x in range(lo):
        out[x] = left
    for x in range(hi, nx):
        out[x] = right


@numba.njit(cache=True, parallel=True, fastmath=True)
def _cost_volume(lf, u, v, alphas, group, halves, out):
    nu, nv, nc, ny, nx = lf.shape
    na = alphas.shape[0]
    nh, ng = halves.shape
    gcount = np.zeros(ng, np.float32)
    for i in range(nu):
        for j in range(nv):
            gcount[group[i, j]] += 1.0
    count = np.zeros(nh, np.float32)  # views per half set
    delta = np.empty((nh, ng), np.float32)
    for h in range(nh):
        for g in range(ng):
            count[h] += halves[h, g] * gcount[g]
            delta[h, g] = halves[h, g] - (halves[h - 1, g] if h > 0 else np.float32(0.0))
    for task in numba.prange(na * ny):
        ia = task // ny
        y = task % ny
        a = alphas[ia]
        s1 = np.zeros((ng, nc, nx), np.float32)
        s2 = np.zeros((ng, nc, nx), np.float32)
        samp = np.empty(nx, np.float32)
        for i in range(nu):
            sy = y + a * u[i]
            fy = np.floor(sy)
            wy = np.float32(sy - fy)
            y0 = min(max(int(fy), 0), ny - 1)
            y1 = min(max(int(fy) + 1, 0), ny - 1)
            for j in range(nv):
                sx = a * v[j]
                fx = np.floor(sx)
                wx = np.float32(sx - fx)
                g = group[i, j]
                for c in range(nc):
                    _sample_row(lf[i, j, c, y0], lf[i, j, c, y1], int(fx), wx, wy, samp)
                    a1 = s1[g, c]
                    a2 = s2[g, c]
                    for x in range(nx):
                        val = samp[x]
                        a1[x] += val
                        a2[x] += val * val
        # half set h = half set h−1 plus the groups entering it minus those leaving it (delta[h])
        best = np.full(nx, np.inf, np.float32)
        t1 = np.zeros((nc, nx), np.float32)
        t2 = np.zeros((nc, nx), np.float32)
        for h in range(nh):
            for g in range(ng):
                d = delta[h, g]
                if d != 0 and gcount[g] > 0:
                    for c in range(nc):
                        b1 = s1[g, c]
                        b2 = s2[g, c]
                        for x in range(nx):
                            t1[c, x] += d * b1[x]
                            t2[c, x] += d * b2[x]
            n = count[h]
            if n < 2:
                continue
            for x in range(nx):
                var = np.float32(0.0)
                for c in range(nc):
                    m = t1[c, x] / n
                    var += max(t2[c, x] / n - m * m, np.float32(0.0))
                best[x] = min(best[x], var)
        out[ia, y] = best


def view_gradients(lf: np.ndarray) -> np.ndarray:
    """Return the horizontal and vertical Sobel derivatives of every view's luma.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field (1 or 3 channels).

    Returns
    -------
    numpy.ndarray
        float32 ``(u, v, y, x, 2)``: ``∂/∂x`` and ``∂/∂y`` per pixel (3×3 Sobel / 8, replicated borders).
    """
    lf = np.asarray(lf, dtype=np.float32)
    if lf.ndim != 5:
        raise ValueError(f"light field must be (u, v, y, x, channel), got shape {lf.shape}")
    out = np.empty(lf.shape[:4] + (2,), np.float32)
    for i in range(lf.shape[0]):
        for j in range(lf.shape[1]):
            g = luma(lf[i, j])
            out[i, j, ..., 0] = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
            out[i, j, ..., 1] = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
    return out


def half_sets(u: np.ndarray, v: np.ndarray, *, directions: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(group, halves)``: each view's group and which groups make up each half set.

    Half set ``h`` holds the views ``(u, v)`` with ``n_h · (u, v) ≥ 0`` for the unit normal
    ``n_h`` at angle ``2π h / directions`` (4: left / right / top / bottom; 8 adds the diagonal
    halves). Views with the same signs of all ``n_h · (u, v)`` share a group, so the kernel
    sums each view once per group, not once per half.
    """
    uu, vv = np.meshgrid(np.asarray(u, float), np.asarray(v, float), indexing="ij")
    ang = 2 * np.pi * np.arange(directions) / directions
    dots = np.cos(ang)[:, None, None] * vv + np.sin(ang)[:, None, None] * uu  # (h, u, v)
    signs = np.sign(np.round(dots, 9)).astype(np.int64)
    keys, group = np.unique(signs.reshape(directions, -1).T, axis=0, return_inverse=True)
    halves = (keys.T >= 0).astype(np.float32)  # (h, group): the group lies in the closed half plane
    return group.reshape(uu.shape).astype(np.int64), halves


def angular_cost_volume(
    lf: np.ndarray, *, u: np.ndarray, v: np.ndarray, alphas: np.ndarray, directions: int = 8
) -> np.ndarray:
    """Return the occlusion-aware angular-variance cost ``(alpha, y, x)`` of a light field.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` float32 light field.
    u, v : numpy.ndarray, keyword-only
        View offsets (the light field's ``u`` / ``v`` coordinates).
    alphas : numpy.ndarray, keyword-only
        The α values to test.
    directions : int, keyword-only
        Number of half sets of views (see :func:`half_sets`): 4, 8, 16, … (≥ 2).

    Returns
    -------
    numpy.ndarray
        float32 ``(len(alphas), y, x)``: per pixel the smallest, over the half sets of
        views, of the variance of the views' samples along the line of disparity α, summed over
        channels. Low cost = photo-consistent.
    """
    lf = np.asarray(lf, dtype=np.float32)
    if lf.ndim != 5:
        raise ValueError(f"light field must be (u, v, y, x, channel), got shape {lf.shape}")
    if directions < 2:
        raise ValueError(f"need at least 2 half sets of views, got directions={directions}")
    planar = np.ascontiguousarray(lf.transpose(0, 1, 4, 2, 3))  # (u, v, channel, y, x)
    alphas = np.asarray(alphas, dtype=np.float32)
    out = np.empty((alphas.size, lf.shape[2], lf.shape[3]), np.float32)
    group, halves = half_sets(u, v, directions=directions)
    _cost_volume(planar, np.asarray(u, np.float32), np.asarray(v, np.float32), alphas, group, halves, out)
    return out
