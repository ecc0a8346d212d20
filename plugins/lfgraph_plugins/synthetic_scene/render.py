"""Kernel: exact per-view rendering of a layered (fronto-parallel planes) scene.

Geometry (the convention of :mod:`lfgraph.model`)
-------------------------------------------------
A layer of disparity ``α`` is a textured plane given in **centre-view coordinates**: its point
``p = (y, x)`` appears at ``p + α·(u, v)`` in view ``(u, v)``. So view ``(u, v)`` at pixel ``q``
shows the layer point ``q − α·(u, v)``, and a refocus that samples view ``(u, v)`` at
``q + α·(u, v)`` (lfgraph's definition) lines every view up on ``p = q``: the layer is sharp at
its own ``α``.

Each layer's texture is a band-limited sum of sinusoids (:mod:`.texture`), evaluated exactly at
the shifted continuous coordinates — no resampling. A finite layer (an object) is a rectangle
``[y0, y1, x0, x1]`` (pixel rows ``y0 … y1−1`` and columns ``x0 … x1−1`` of the centre view);
its pixel coverage in a view is the exact area fraction of each pixel's unit box covered by the
shifted rectangle (anti-aliased edges), composited "over" the layers behind it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfgraph.model import view_offsets
from lfgraph_plugins.synthetic_scene.texture import Texture, evaluate


@dataclass(frozen=True)
class Layer:
    """One fronto-parallel layer.

    Attributes
    ----------
    name : str
    alpha : float
        Disparity (pixels per unit view offset); the layer is sharp at this α.
    rect : (y0, y1, x0, x1) or None
        Extent in centre-view pixels (half-open); ``None`` for the infinite background.
    texture : Texture
    color : (3,) array
        Mean RGB value.
    contrast : float
        Texture amplitude: values are ``color + contrast·texture`` (texture in [−1, 1]).
    """

    name: str
    alpha: float
    rect: tuple[int, int, int, int] | None
    texture: Texture
    color: np.ndarray
    contrast: float


def coverage(q: np.ndarray, lo: float, hi: float, shift: float) -> np.ndarray:
    """Fraction of each unit pixel box ``[q − ½, q + ½]`` inside ``[lo − ½ + shift, hi − ½ + shift]``.

    Parameters
    ----------
    q : numpy.ndarray
        Pixel centres (integers) along one axis.
    lo, hi : float
        Half-open pixel range of the rectangle in centre-view coordinates.
    shift : float
        The rectangle's displacement in this view (``α·u`` or ``α·v``).

    Returns
    -------
    numpy.ndarray
        Coverage in [0, 1], same shape as ``q``.
    """
    q = np.asarray(q, dtype=np.float64)
    left = np.maximum(q - 0.5, lo - 0.5 + shift)
    right = np.minimum(q + 0.5, hi - 0.5 + shift)
    return np.clip(right - left, 0.0, 1.0)


def render_view(layers: list[Layer], u: float, v: float, *, size: tuple[int, int]) -> np.ndarray:
    """Render view ``(u, v)`` of layers listed **far to near**.

    Parameters
    ----------
    layers : list of Layer
        Back to front; the first should be the (infinite) background.
    u, v : float
        View offsets (row, column).
    size : (int, int), keyword-only
        ``(ny, nx)`` pixels.

    Returns
    -------
    numpy.ndarray
        float64 ``(ny, nx, 3)``.
    """
    ny, nx = size
    qy = np.arange(ny, dtype=np.float64)
    qx = np.arange(nx, dtype=np.float64)
    out = np.zeros((ny, nx, 3))
    for layer in layers:
        sy, sx = layer.alpha * u, layer.alpha * v
        if layer.rect is None:
            tex = evaluate(layer.texture, qy - sy, qx - sx)
            out[:] = layer.color + layer.contrast * tex[:, :, None]
            continue
        y0, y1, x0, x1 = layer.rect
        cy = coverage(qy, y0, y1, sy)
        cx = coverage(qx, x0, x1, sx)
        rows, cols = np.flatnonzero(cy > 0), np.flatnonzero(cx > 0)
        if rows.size == 0 or cols.size == 0:
            continue
        ys = slice(rows[0], rows[-1] + 1)
        xs = slice(cols[0], cols[-1] + 1)
        tex = evaluate(layer.texture, qy[ys] - sy, qx[xs] - sx)
        value = layer.color + layer.contrast * tex[:, :, None]
        cov = (cy[ys][:, None] * cx[xs][None, :])[:, :, None]
        region = out[ys, xs]
        region += cov * (value - region)
    return out


def render_light_field(layers: list[Layer], *, views: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """Render every view of a layered scene.

    Parameters
    ----------
    layers : list of Layer
        Far to near.
    views : (int, int), keyword-only
        ``(n_u, n_v)``; view offsets are :func:`lfgraph.model.view_offsets`.
    size : (int, int), keyword-only
        ``(ny, nx)``.

    Returns
    -------
    numpy.ndarray
        float32 ``(n_u, n_v, ny, nx, 3)``.
    """
    us, vs = view_offsets(views[0]), view_offsets(views[1])
    lf = np.empty((len(us), len(vs), size[0], size[1], 3), dtype=np.float32)
    for i, u in enumerate(us):
        for j, v in enumerate(vs):
            lf[i, j] = render_view(layers, u, v, size=size)
    return lf


def centre_alpha_map(layers: list[Layer], *, size: tuple[int, int]) -> np.ndarray:
    """α of the front-most layer covering each pixel of the centre view ``(u, v) = (0, 0)``.

    A pixel belongs to a rectangle when its centre lies inside it (coverage > ½).

    Returns
    -------
    numpy.ndarray
        float32 ``(ny, nx)``.
    """
    ny, nx = size
    out = np.full((ny, nx), np.nan, dtype=np.float32)
    for layer in layers:
        if layer.rect is None:
            out[:] = layer.alpha
            continue
        y0, y1, x0, x1 = layer.rect
        out[max(y0, 0) : max(min(y1, ny), 0), max(x0, 0) : max(min(x1, nx), 0)] = layer.alpha
    return out
