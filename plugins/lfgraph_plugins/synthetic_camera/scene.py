"""Kernel: the scene of the synthetic camera — textured planes (fronto-parallel or posed) and ray shading.

:func:`resolve_scene` turns :class:`SceneParams` into :class:`Plane` objects (nearest first,
then the background) with their rasters; :func:`shade` returns the radiance of rays given by
their lenslet centres ``c`` and offsets ``δ`` (see :mod:`.optics`): the ray meets the plane at
distance ``Z`` at scene ``−(P_Z·c − B_Z·δ)``, and the nearest plane whose rectangle holds that
point is what it sees (occlusion). Posed objects and a yawed camera (:mod:`.poses`) make posed
planes, intersected in 3-D by :func:`.kernels.ray_hit_general` with a depth test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lfgraph_plugins.synthetic_camera.optics import Optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, PlaneObject, SceneParams, TextureSpec
from lfgraph_plugins.synthetic_camera.poses import PlanePose, camera_pose, object_rotation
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
    pose: PlanePose | None = None  # posed (tilted, or seen by a yawed camera); None: fronto-parallel at distance
    tex_centre: tuple[float, float] = (0.0, 0.0)  # texture coordinates of the pose's centre
    zmin: float | None = None  # nearest depth the plane reaches (m); None: distance

    @property
    def nearest(self) -> float:
        return self.distance if self.zmin is None else self.zmin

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
    if camera.yaw_deg != 0 or any(o.posed for o in objects):
        return _resolve_posed(camera, objects, bg, opt)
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
        (w, h), (cx, cy) = o.extent_m(), o.centre_m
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


def _resolve_posed(camera: CameraParams, objects: list[PlaneObject], bg, opt: Optics) -> list[Plane]:
    """Planes in the lens frame of the (yawed) camera (:mod:`.poses`), sorted by the nearest depth they reach."""
    planes = []
    for o in objects:
        (w, h), (cx, cy) = o.extent_m(), o.centre_m
        pose = camera_pose(object_rotation(o.rotation_deg), np.array([cx, cy, o.distance_m]),
                           yaw_deg=camera.yaw_deg, stop_m=opt.stop)
        depths = pose.corners((w, h))[:, 2]
        if depths.min() <= opt.f * 1.01:
            raise ValueError(f"object {o.name!r} reaches {depths.min():.4g} m, not beyond the main lens' focal length "
                             f"({opt.f:g} m): the camera cannot image it")
        z = float(pose.centre[2])
        feature = o.texture.feature_m or opt.feature_size(z)
        tex = make_texture(o.texture, width_m=w, height_m=h, feature_m=feature, x0=cx - w / 2, y0=cy - h / 2)
        planes.append(Plane(o.name, z, opt.coeffs(z), (cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2), tex,
                            o.texture, feature, pose=pose, tex_centre=(cx, cy), zmin=float(depths.min())))
    planes.sort(key=lambda pl: pl.nearest)
    if bg is not None:
        z = bg.distance_m
        if z <= opt.f * 1.01:
            raise ValueError(f"background at {z:g} m is not beyond the focal length ({opt.f:g} m)")
        pose = camera_pose(np.eye(3), np.array([0.0, 0.0, z]), yaw_deg=camera.yaw_deg, stop_m=opt.stop)
        x0, x1, y0, y1 = _yawed_extent(_field_extent(camera, opt, z), z - opt.stop, camera.yaw_deg)
        feature = bg.texture.feature_m or opt.feature_size(z)
        tex = make_texture(bg.texture, width_m=x1 - x0, height_m=y1 - y0, feature_m=feature, x0=x0, y0=y0)
        planes.append(Plane("background", z, opt.coeffs(z), None, tex, bg.texture, feature, pose=pose,
                            tex_centre=(0.0, 0.0), zmin=0.0))  # last; 0: never skipped by the depth bound
    return planes


def _yawed_extent(extent: tuple[float, float, float, float], depth: float, yaw_deg: float):
    """The world-plane rectangle (at ``depth`` beyond the projection centre) a camera yawed by ``yaw_deg`` sees,
    from the rectangle ``extent`` it sees at yaw 0."""
    x0, x1, y0, y1 = extent
    if yaw_deg == 0:
        return extent
    left, right = np.arctan2(-x0, depth), np.arctan2(x1, depth)
    yaw = np.radians(yaw_deg)
    a, b = yaw - left, yaw + right
    if max(abs(a), abs(b)) >= np.radians(85):
        raise ValueError(f"camera yaw {yaw_deg:g}° looks along the background plane (its field reaches "
                         f"{np.degrees(max(abs(a), abs(b))):.0f}° from the plane's normal)")
    grow = 1 / np.cos(max(abs(a), abs(b)))
    return (float(depth * np.tan(a)), float(depth * np.tan(b)), float(y0 * grow), float(y1 * grow))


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
    posed: np.ndarray      # (n,) bool
    pose: np.ndarray       # (n, 14) float64: R row-major, centre, texture centre
    zmin: np.ndarray       # (n,) float64 nearest depth (fronto-parallel: the distance)
    lens: np.ndarray       # (7,) float64: general path?, k1, k2, L_M/L_m, (1 − L_M/f)/L_m, 1/f, stop


def lens_vector(opt: Optics | None, planes: list[Plane]) -> np.ndarray:
    """The ``lens`` constants of :func:`.kernels.ray_hit_general`; all zero (the fast path) when
    no plane is posed and the main lens has no distortion."""
    if opt is None:
        if any(pl.pose is not None for pl in planes):
            raise ValueError("posed planes need the camera's optics to be shaded")
        return np.zeros(7)
    k1, k2 = opt.camera.distortion
    general = any(pl.pose is not None for pl in planes) or k1 != 0 or k2 != 0
    lm, lmm, f = opt.lens_mla, opt.mla_sensor, opt.f
    return np.array([1.0 if general else 0.0, k1, k2, lm / lmm, (1 - lm / f) / lmm, 1 / f, opt.stop])


def pack_scene(planes: list[Plane], opt: Optics | None = None) -> PackedScene:
    """Pack ``planes`` (from :func:`resolve_scene`) for :mod:`.kernels`; ``opt`` gives the lens constants."""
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
        tex_texel=np.array([pl.texture.texel for pl in planes], f32), tex_data=data,
        posed=np.array([pl.pose is not None for pl in planes], np.bool_), pose=_pose_rows(planes),
        zmin=np.array([pl.nearest if pl.pose is not None else pl.distance for pl in planes], np.float64),
        lens=lens_vector(opt, planes))


def _pose_rows(planes: list[Plane]) -> np.ndarray:
    out = np.zeros((len(planes), 14))
    for k, pl in enumerate(planes):
        if pl.pose is not None:
            out[k, :9] = pl.pose.rotation.reshape(-1)
            out[k, 9:12] = pl.pose.centre
            out[k, 12:] = pl.tex_centre
        else:
            out[k, :9] = np.eye(3).reshape(-1)
    return out


def shade(planes: list[Plane] | PackedScene, cx: np.ndarray, cy: np.ndarray, dx: np.ndarray, dy: np.ndarray,
          channel: np.ndarray | None = None, *, opt: Optics | None = None) -> np.ndarray:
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
        rectangle holds the ray's hit point is what it sees; see :func:`.kernels.ray_hit_planar`).
    """
    from lfgraph_plugins.synthetic_camera import kernels

    scene = planes if isinstance(planes, PackedScene) else pack_scene(planes, opt)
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
        kernel = kernels.shade_rays_general if kernels.is_general(scene.lens) else kernels.shade_rays
        kernel(*scene, cx, cy, dx, dy, chan, out)
    return out if channel is None else out[:, 0]
