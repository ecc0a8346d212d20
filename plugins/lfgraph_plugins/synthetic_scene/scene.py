"""Kernel: a deterministic layered test scene with ground-truth α and per-object ROIs.

The scene is an infinite textured background plane and rectangular textured objects, each a
fronto-parallel plane of known disparity α (it is sharp when refocused at that α; see
:mod:`.render` for the geometry). Occlusion order: with ``nearer="larger-alpha"`` (default) a
larger α is nearer to the camera — the paper's objects at 20, 25 and 30 cm become α = 1.2, 0.3
and −0.8 in front of a background at −1.5 — and with ``"smaller-alpha"`` the reverse (the HCI
convention, where α = −disparity). The background must be the farthest layer. Objects at equal
α are drawn in list order (later over earlier).

Everything random is drawn from ``numpy.random.default_rng([seed, crc32(name)])`` per layer, so
a layer's look depends only on the seed and its own name.
"""

from __future__ import annotations

import zlib
from typing import Any, Mapping, Sequence

import numpy as np
import xarray as xr

from lfgraph.model import ATTR_CAMERA, ATTR_GROUND_TRUTH, json_attr, make_light_field, view_offsets
from lfgraph_plugins.synthetic_scene.render import Layer, centre_alpha_map, render_light_field
from lfgraph_plugins.synthetic_scene.rois import object_roi
from lfgraph_plugins.synthetic_scene.texture import make_texture

NEARER = ("larger-alpha", "smaller-alpha")
BACKGROUND = "background"
GT_ALPHA_VAR = "gt_alpha"
_NOISE_STREAM = 0x6E6F697365

#: The default scene (three objects before a background), in centre-view pixels of 160×240.
DEFAULT_OBJECTS: tuple[dict[str, Any], ...] = (
    {"name": "obj1", "alpha": 1.2, "rect": (40, 140, 12, 80), "texture": {"kind": "noise", "scale": 6.0}},
    {"name": "obj2", "alpha": 0.3, "rect": (20, 110, 92, 150), "texture": {"kind": "noise", "scale": 6.0}},
    {"name": "obj3", "alpha": -0.8, "rect": (30, 135, 162, 228), "texture": {"kind": "noise", "scale": 6.0}},
)
DEFAULT_BACKGROUND: dict[str, Any] = {"alpha": -1.5, "texture": {"kind": "noise", "scale": 10.0}}


def _rng(seed: int, name: str) -> np.random.Generator:
    if int(seed) < 0:
        raise ValueError(f"seed must be ≥ 0, got {seed}")
    return np.random.default_rng([int(seed), zlib.crc32(name.encode("utf-8"))])


def make_layer(spec: Mapping[str, Any], *, seed: int, name: str, rect=None) -> Layer:
    """Build one :class:`Layer` from a spec ``{alpha, texture: {kind, scale, contrast}, color}``."""
    rng = _rng(seed, name)
    tex = dict(spec.get("texture") or {})
    kind = str(tex.get("kind", "noise"))
    contrast = 0.0 if kind == "flat" else float(tex.get("contrast", 0.3))
    color = spec.get("color")
    color = rng.uniform(0.3, 0.7, size=3) if color is None else np.asarray(color, dtype=np.float64)
    if color.shape != (3,):
        raise ValueError(f"layer {name!r}: color must be [r, g, b], got {list(np.ravel(color))}")
    if contrast < 0 or np.any(color - contrast < 0) or np.any(color + contrast > 1):
        raise ValueError(
            f"layer {name!r}: color {np.round(color, 3).tolist()} ± contrast {contrast} leaves [0, 1]"
        )
    texture = make_texture(kind, scale=float(tex.get("scale", 6.0)), rng=rng)
    return Layer(name, float(spec["alpha"]), rect, texture, color, contrast)


def scene_layers(
    objects: Sequence[Mapping[str, Any]],
    background: Mapping[str, Any],
    *,
    seed: int,
    nearer: str = "larger-alpha",
) -> list[Layer]:
    """Return the layers far → near (background first), validating the scene.

    Raises
    ------
    ValueError
        For duplicate or reserved names, empty rects, an unknown ``nearer`` or a background
        that is not the farthest layer.
    """
    if nearer not in NEARER:
        raise ValueError(f"nearer must be one of {NEARER}, got {nearer!r}")
    sign = 1.0 if nearer == "larger-alpha" else -1.0
    bg = make_layer(background, seed=seed, name=BACKGROUND)
    layers, names = [], set()
    for spec in objects:
        name = str(spec["name"])
        if name == BACKGROUND or name in names:
            raise ValueError(f"object name {name!r} is {'reserved' if name == BACKGROUND else 'used twice'}")
        names.add(name)
        y0, y1, x0, x1 = (int(c) for c in spec["rect"])
        if not (y0 < y1 and x0 < x1):
            raise ValueError(f"object {name!r}: rect [{y0}, {y1}, {x0}, {x1}] is empty (need y0 < y1, x0 < x1)")
        layer = make_layer(spec, seed=seed, name=name, rect=(y0, y1, x0, x1))
        if sign * layer.alpha < sign * bg.alpha:
            raise ValueError(
                f"object {name!r} (α = {layer.alpha}) is behind the background (α = {bg.alpha}) "
                f"with nearer = {nearer!r}; the background must be the farthest layer"
            )
        layers.append(layer)
    layers.sort(key=lambda layer: sign * layer.alpha)  # stable: ties keep list order
    return [bg] + layers


def make_scene(
    *,
    objects: Sequence[Mapping[str, Any]] = DEFAULT_OBJECTS,
    background: Mapping[str, Any] = DEFAULT_BACKGROUND,
    seed: int = 0,
    views: tuple[int, int] = (13, 13),
    size: tuple[int, int] = (160, 240),
    nearer: str = "larger-alpha",
    noise: float = 0.0,
) -> xr.Dataset:
    """Render the layered scene as a light-field dataset with its ground truth.

    Parameters
    ----------
    objects : sequence of mapping, keyword-only
        ``{name, alpha, rect: [y0, y1, x0, x1], texture: {kind, scale, contrast}, color}``.
    background : mapping, keyword-only
        ``{alpha, texture, color}`` of the infinite background plane.
    seed : int, keyword-only
    views : (int, int), keyword-only
        ``(n_u, n_v)``.
    size : (int, int), keyword-only
        ``(ny, nx)`` pixels.
    nearer : {"larger-alpha", "smaller-alpha"}, keyword-only
        Which α is nearer (occludes).
    noise : float, keyword-only
        Standard deviation of added Gaussian noise (then clipped to [0, 1]).

    Returns
    -------
    xarray.Dataset
        ``lf`` and ``gt_alpha`` (y, x: α of the visible layer in the centre view); attrs
        ``ground_truth = {"objects": {name: {"alpha", "rect"}}, "background": {"alpha"}, …}``,
        ``rois = {name: [y0, y1, x0, x1]}`` and ``camera = "synthetic-scene"``.
    """
    n_u, n_v = (int(n) for n in views)
    ny, nx = (int(n) for n in size)
    if n_u < 1 or n_v < 1 or ny < 1 or nx < 1:
        raise ValueError(f"views {n_u}×{n_v} and size {ny}×{nx} must be positive")
    if noise < 0:
        raise ValueError(f"noise must be ≥ 0, got {noise}")
    layers = scene_layers(objects, background, seed=seed, nearer=nearer)
    max_u = float(np.abs(view_offsets(n_u)).max())
    max_v = float(np.abs(view_offsets(n_v)).max())
    rois = {}
    for k, layer in enumerate(layers[1:], start=1):
        occluders = [(o.rect, o.alpha) for o in layers[k + 1 :]]
        rois[layer.name] = object_roi(layer.rect, layer.alpha, max_u=max_u, max_v=max_v,
                                      size=(ny, nx), occluders=occluders, name=layer.name)
    lf = render_light_field(layers, views=(n_u, n_v), size=(ny, nx))
    if noise > 0:
        lf += np.random.default_rng([int(seed), _NOISE_STREAM]).normal(0.0, noise, size=lf.shape).astype(np.float32)
        np.clip(lf, 0.0, 1.0, out=lf)
    order = [o["name"] for o in objects]
    by_name = {layer.name: layer for layer in layers[1:]}
    truth = {
        "source": "synthetic-scene",
        "objects": {n: {"alpha": by_name[n].alpha, "rect": list(by_name[n].rect)} for n in order},
        "background": {"alpha": layers[0].alpha},
        "nearer": nearer,
        "alpha": GT_ALPHA_VAR,
    }
    attrs = {ATTR_CAMERA: "synthetic-scene", ATTR_GROUND_TRUTH: truth, "rois": {n: rois[n] for n in order}}
    ds = make_light_field(lf, attrs=json_attr(attrs))
    ds[GT_ALPHA_VAR] = (("y", "x"), centre_alpha_map(layers, size=(ny, nx)))
    return ds
