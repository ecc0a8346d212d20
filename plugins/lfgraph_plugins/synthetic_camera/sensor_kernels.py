"""Compiled (numba) kernels of the synthetic camera's sensor: exposure levels, digital numbers and
the aperture-stop weight of the ideal views (split from :mod:`.kernels`, same arithmetic)."""

from __future__ import annotations

import numba
import numpy as np

from lfgraph_plugins.synthetic_camera.kernels import _JIT


@numba.njit(**_JIT)
def exposure_levels(irradiance, exposure, resp, chan_sites, row0, out):
    """``out = float64(irradiance · exposure · resp[colour])`` (float32 products, as numpy did)."""
    for i in range(irradiance.shape[0]):
        r = (row0 + i) % 2
        for j in range(irradiance.shape[1]):
            out[i, j] = np.float64(irradiance[i, j] * exposure * resp[chan_sites[r, j % 2]])


@numba.njit(**_JIT)
def digital_numbers(level, scale, black, span, top, out):
    """``out = uint16(clip(rint(black + span · level / scale), 0, top))`` (float64)."""
    for i in range(level.shape[0]):
        for j in range(level.shape[1]):
            v = level[i, j]
            if scale != 1.0:
                v = v / scale
            dn = np.rint(black + span * v)
            out[i, j] = np.uint16(min(max(dn, 0.0), top))


@numba.njit(**_JIT)
def stop_weight(ddx_pix, ddy_pix, mx_tail, my_tail, lm2, out):
    """``out[k] = 1 / (1 + (dx² + dy²) / lm2)²`` with ``dx = ddx_pix[k] + mx_tail`` (float64, then float32)."""
    ny, nx = mx_tail.shape
    for k in range(ddx_pix.shape[0]):
        for y in range(ny):
            for x in range(nx):
                dx = ddx_pix[k] + mx_tail[y, x]
                dy = ddy_pix[k] + my_tail[y, x]
                q = 1.0 + (dx * dx + dy * dy) / lm2
                out[k, y, x] = np.float32(1.0 / (q * q))
