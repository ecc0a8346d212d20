"""Kernel: the scene of the synthetic camera — textured fronto-parallel planes and ray shading.

:func:`resolve_scene` turns :class:`SceneParams` into :class:`Plane` objects (nearest first,
then the background) with their rasters; :func:`shade` returns the radiance of rays given by
their lenslet centres ``c`` and offsets ``δ`` (see :mod:`.optics`): the ray meets the plane at
distance ``Z`` at scene ``−(P_Z·c − B_Z·δ)``, and the nearest plane whose rectangle holds that
point is what it sees (occlusion).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lfgraph_plugins.synthetic_camera.optics import Optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, PlaneObject, SceneParams, TextureSpec
from lfgraph_plugins.synthetic_camera.textures import Texture, make_texture

#: Objects less tall than this (decoded pixels) get noise instead of text (small frames).
MIN_TEXT_PIXELS = 40
#: The seed paper's scene: three objects at 20, 25 and 30 cm, side by side, as fractions of the
#: frame (centre x, centre y, width, height) in the centre view.
PAPER_OBJECTS = (
    ("lion", 0.20, (0.20, 0.50, 0.24, 0.46),
     TextureSpec(kind="noise", seed=1, contrast=0.9, colour=(0.85, 0.62, 0.32))),
    ("rhino", 0.25, (0.50, 0.48, 0.24, 0.50),
     TextureSpec(kind="text", seed=2, contrast=0.85, colour=(0.80, 0.80, 0.76))),
    ("bear", 0.30, (0.80, 0.52, 0.24, 0.46),
     TextureSpec(kind="noise", seed=3, contrast=0.9, colour=(0.62, 0.42, 0.26))),
)


@dataclass(frozen=True)
class Plane:
    """One scene plane: ``rect = (x0, x1, y0, y1)`` in scene metres, ``None`` for the background."""

    name: str
    distance: float
    coeffs: tuple[float, float]  # (P_Z, B_Z)
    rect: tuple[float, float, float, float] | None
    texture: Texture
    spec: TextureSpec
    feature: float
    raw_rows: tuple[float, float] = (-np.inf, np.inf)  # sensor rows whose rays can meet it

    def may_hit(self, r0: float, r1: float) -> bool:
        """Whether rays of sensor rows ``[r0, r1)`` can meet this plane."""
        return self.raw_rows[0] < r1 and self.raw_rows[1] >= r0


def default_objects(camera: CameraParams, opt: Optics) -> list[PlaneObject]:
    """The paper's three objects (``lion`` 0.20 m, ``rhino`` 0.25 m, ``bear`` 0.30 m) fitted to the frame."""
    h, w = camera.height, camera.width
    out = []
    for name, z, (fx, fy, fw, fh), tex in PAPER_OBJECTS:
        xa, ya = opt.raw_to_world((fy - fh / 2) * (h - 1), (fx - fw / 2) * (w - 1), z)
        xb, yb = opt.raw_to_world((fy + fh / 2) * (h - 1), (fx + fw / 2) * (w - 1), z)
        if tex.kind == "text" and fh * h / opt.spacing < MIN_TEXT_PIXELS:  # no room for a text line
            tex = tex.model_copy(update={"kind": "noise"})
        out.append(PlaneObject(name=name, distance_m=z, centre_m=(float(xa + xb) / 2, float(ya + yb) / 2),
                               size_m=(float(abs(xb - xa)), float(abs(yb - ya))), texture=tex))
    return out


def resolve_scene(camera: CameraParams, scene: SceneParams, opt: Optics) -> list[Plane]:
    """Build the planes of ``scene`` for ``camera``, nearest first, background last.

    Raises
    ------
    ValueError
        When an object is not beyond the focal length or the default objects would fall behind
        the background.
    """
    objects = default_objects(camera, opt) if scene.objects is None else list(scene.objects)
    bg = scene.background
    for o in objects:
        if o.distance_m <= opt.f * 1.01:
            raise ValueError(f"object {o.name!r} at {o.distance_m:g} m is not beyond the main lens' "
                             f"focal length ({opt.f:g} m): the camera cannot image it")
        if bg is not None and o.distance_m >= bg.distance_m:
            raise ValueError(f"object {o.name!r} at {o.distance_m:g} m is not in front of the "
                             f"background plane at {bg.distance_m:g} m")
    planes = []
    for o in sorted(objects, key=lambda o: o.distance_m):
        feature = o.texture.feature_m or opt.feature_size(o.distance_m)
        (w, h), (cx, cy) = o.size_m, o.centre_m
        tex = make_texture(o.texture, width_m=w, height_m=h, feature_m=feature, x0=cx - w / 2, y0=cy - h / 2)
        ry, _ = opt.world_to_raw(np.array([cx, cx]), np.array([cy - h / 2, cy + h / 2]), o.distance_m)
        reach = abs(opt.kappa(o.distance_m)) * opt.mi_radius / opt.pix + 2 * opt.grid.pitch_x + 2
        planes.append(Plane(o.name, o.distance_m, opt.coeffs(o.distance_m),
                            (cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2), tex, o.texture, feature,
                            (float(ry.min() - reach), float(ry.max() + reach))))
    if bg is not None:
        z = bg.distance_m
        if z <= opt.f * 1.01:
            raise ValueError(f"background at {z:g} m is not beyond the focal length ({opt.f:g} m)")
        feature = bg.texture.feature_m or opt.feature_size(z)
        x0, x1, y0, y1 = _field_extent(camera, opt, z)
        tex = make_texture(bg.texture, width_m=x1 - x0, height_m=y1 - y0, feature_m=feature, x0=x0, y0=y0)
        planes.append(Plane("background", z, opt.coeffs(z), None, tex, bg.texture, feature))
    return planes


def _field_extent(camera: CameraParams, opt: Optics, z: float) -> tuple[float, float, float, float]:
    """Scene rectangle at ``z`` that every ray of the camera can reach (with a margin)."""
    xa, ya = opt.raw_to_world(np.array([0.0, camera.height - 1.0]), np.array([0.0, camera.width - 1.0]), z)
    _, b = opt.coeffs(z)
    margin = abs(b) * opt.mi_radius * 1.5 + opt.feature_size(z, 4 * opt.grid.pitch_x / opt.spacing)
    return (float(xa.min()) - margin, float(xa.max()) + margin, float(ya.min()) - margin, float(ya.max()) + margin)


class PackedScene(NamedTuple):
    """The planes as flat arrays for the compiled kernels (:mod:`.kernels`), nearest first."""

    p: np.ndarray          # (n,) float32 P_Z
    b: np.ndarray          # (n,) float32 B_Z
    has_rect: np.ndarray   # (n,) bool: False for the (infinite) background
    rect: np.ndarray       # (n, 4) float32 (x0, x1, y0, y1), scene metres
    tex_off: np.ndarray    # (n,) int64 start of the raster in tex_data
    tex_h: np.ndarray      # (n,) int64
    tex_w: np.ndarray      # (n,) int64
    tex_x0: np.ndarray     # (n,) float32
    tex_y0: np.ndarray     # (n,) float32
    tex_texel: np.ndarray  # (n,) float32
    tex_data: np.ndarray   # concatenated (3, h, w) float32 rasters


def pack_scene(planes: list[Plane]) -> PackedScene:
    """Pack ``planes`` (from :func:`resolve_scene`) for :mod:`.kernels`."""
    n = len(planes)
    f32 = np.float32
    rect = np.zeros((max(n, 1), 4), f32)[:n]
    for k, pl in enumerate(planes):
        if pl.rect is not None:
            rect[k] = [f32(v) for v in pl.rect]
    sizes = [pl.texture.data.size for pl in planes]
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64) if n else np.zeros(0, np.int64)
    data = (np.concatenate([pl.texture.data.reshape(-1) for pl in planes]) if n
            else np.zeros(1, f32)).astype(f32, copy=False)
    return PackedScene(
        p=np.array([pl.coeffs[0] for pl in planes], f32), b=np.array([pl.coeffs[1] for pl in planes], f32),
        has_rect=np.array([pl.rect is not None for pl in planes], np.bool_), rect=rect, tex_off=off,
        tex_h=np.array([pl.texture.data.shape[1] for pl in planes], np.int64),
        tex_w=np.array([pl.texture.data.shape[2] for pl in planes], np.int64),
        tex_x0=np.array([pl.texture.x0 for pl in planes], f32), tex_y0=np.array([pl.texture.y0 for pl in planes], f32),
        tex_texel=np.array([pl.texture.texel for pl in planes], f32), tex_data=data)


def shade(planes: list[Plane] | PackedScene, cx: np.ndarray, cy: np.ndarray, dx: np.ndarray, dy: np.ndarray,
          channel: np.ndarray | None = None) -> np.ndarray:
    """Radiance seen along rays (lenslet centre ``c``, offset ``δ``; flat float32 arrays, metres).

    Parameters
    ----------
    planes : list of Plane or PackedScene
        From :func:`resolve_scene` (nearest first), or already packed by :func:`pack_scene`.
    cx, cy, dx, dy : numpy.ndarray
        1-D arrays of equal length.
    channel : numpy.ndarray, optional
        Channel index per ray; ``None`` returns ``(n, 3)`` RGB.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` or ``(n, 3)`` float32; 0 where a ray meets no plane (the nearest plane whose
        rectangle holds the ray's hit point is what it sees; see :func:`.kernels.ray_hit`).
    """
    from lfgraph_plugins.synthetic_camera.kernels import shade_rays

    scene = planes if isinstance(planes, PackedScene) else pack_scene(planes)
    f32 = lambda a: np.ascontiguousarray(a, np.float32)  # noqa: E731
    cx, cy, dx, dy = f32(cx), f32(cy), f32(dx), f32(dy)
    n = cx.shape[0]
    if channel is None:
        out = np.zeros((n, 3), np.float32)
        chan = np.zeros(0, np.int64)
    else:
        out = np.zeros((n, 1), np.float32)
        chan = np.ascontiguousarray(channel, np.int64)
    if len(scene.p):
        shade_rays(*scene, cx, cy, dx, dy, chan, out)
    return out if channel is None else out[:, 0]
