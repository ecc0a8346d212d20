"""Kernel: the geometry of the thin-lens plenoptic 1.0 camera, and the α of a depth.

Frame
-----
The optical axis meets the sensor at the principal point ``pp`` (the frame centre plus
``optical_centre_offset_m``). Lateral physical coordinates are ``(raw − pp)·pixel_pitch``; the
scene coordinates of a hit are their negatives (the raw readout is turned 180°, as cameras do,
so the decoded views are upright). Along the axis: sensor, MLA ``L_m`` in front of it (the
lenslet focal length: plenoptic 1.0), main lens ``L_M`` in front of the MLA with
``1/f = 1/L_M + 1/z₀`` (``z₀`` = focus distance), aperture stop (radius ``f/(2N)``) a distance
``s`` in front of the lens (``s = f``, the front focal plane, by default).

Rays
----
A sensor point ``s`` behind the lenslet centre ``c`` defines the ray through ``c`` (pinhole
lenslet). With ``δ = s − c``, it leaves the lens at height ``h = c − δ·L_M/L_m`` with slope
``−δ/L_m − h/f`` and reaches the plane at distance ``Z`` in front of the lens at

    X(Z) = P_Z·c − B_Z·δ,    P_Z = 1 − Z/f,    B_Z = (L_M·P_Z + Z) / L_m.

The stop plane (``Z = s``) gives ``P_s``, ``B_s``. The ray through the stop centre marks the
micro-image centre ``m = c / g``, ``g = B_s / (B_s + P_s)`` (``g = 1`` when telecentric), and a
sensor point at ``δ_rel = s − m`` passes the stop iff ``|δ_rel| ≤ f / (2N·B_s)`` (the micro-image
radius, ``L_m/(2N)`` = 7.25 px for the Illum defaults). The :class:`GridModel` of the camera is
the lattice of micro-image centres — what a white image shows.

α of a depth
------------
Fix a scene point at distance ``Z`` and a view (a fixed ``δ_rel``): ``X = g·M_Z·m − B_Z·δ_rel``
with ``M_Z = P_Z − B_Z·P_s/B_s``, so the micro-image centre that sees it moves by

    κ(Z) = dm/dδ_rel = B_Z / (g·M_Z)        [telecentric: κ = (L_M − L(Z)) / L_m]

sensor metres per metre of ``δ_rel``, where ``L(Z) = f·Z/(Z − f)`` is the image distance of
``Z``. A view step is ``step`` raw pixels of ``δ_rel`` and a decoded pixel is ``spacing`` raw
pixels of ``m``, hence the disparity per view step, lfgraph's α (:mod:`lfgraph.model`):

    α(Z) = κ(Z) · step / spacing.

Nearer than focus ``L(Z) > L_M`` gives α < 0, farther α > 0, the paper's signs; α(z₀) = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from lfgraph_plugins.lenslet.grid_model import GridModel, lftoolbox_block
from lfgraph_plugins.synthetic_camera.params import CameraParams

HEX_Y = math.sqrt(3.0) / 2.0


@dataclass(frozen=True)
class Optics:
    """Derived geometry of a :class:`CameraParams` (build with :func:`optics`)."""

    camera: CameraParams
    f: float                # main-lens focal length (m)
    lens_mla: float         # L_M (m)
    mla_sensor: float       # L_m (m)
    stop: float             # stop distance in front of the lens (m)
    p_stop: float
    b_stop: float
    g: float                # lenslet centre = g · micro-image centre (physical, axis-relative)
    mi_radius: float        # micro-image radius (m of δ_rel)
    pix: float
    pp: tuple[float, float]  # principal point (y, x), raw pixels
    grid: GridModel          # micro-image centres
    steps: tuple[float, float]  # decoded view step (y, x), raw px of δ_rel along the grid axes
    spacing: float           # decoded pixel spacing, raw px along the grid axes
    decoded_shape: tuple[int, int]

    @property
    def exit_pupil(self) -> float:
        """Exit-pupil distance in front of the MLA (m); ``inf`` when telecentric."""
        return math.inf if self.p_stop == 0 else self.lens_mla + self.stop * self.f / (self.f - self.stop)

    def coeffs(self, z: float) -> tuple[float, float]:
        """``(P_Z, B_Z)`` of the plane at distance ``z`` in front of the lens."""
        p = 1.0 - z / self.f
        return p, (self.lens_mla * p + z) / self.mla_sensor

    def image_distance(self, z: float) -> float:
        """Thin-lens image distance ``L(z) = f·z/(z − f)`` (m)."""
        return self.f * z / (z - self.f)

    def kappa(self, z: float) -> float:
        """Micro-image-centre shift per unit sensor offset of a point at distance ``z``."""
        p, b = self.coeffs(z)
        return b / (self.g * (p - b * self.p_stop / self.b_stop))

    def alpha(self, z: float) -> tuple[float, float]:
        """``(α_u, α_v)``: decoded-view disparity per view step along u (rows) and v (columns)."""
        k = self.kappa(z)
        return k * self.steps[0] / self.spacing, k * self.steps[1] / self.spacing

    def centre_scale(self, z: float) -> float:
        """Scene metres per sensor metre of micro-image centre in the centre view, at ``z``."""
        p, b = self.coeffs(z)
        return -self.g * (p - b * self.p_stop / self.b_stop)

    def world_to_raw(self, xw, yw, z: float) -> tuple[np.ndarray, np.ndarray]:
        """Raw ``(y, x)`` of the micro-image centre seeing scene point ``(xw, yw, z)`` in the centre view."""
        s = self.centre_scale(z) * self.pix
        return np.asarray(yw) / s + self.pp[0], np.asarray(xw) / s + self.pp[1]

    def raw_to_world(self, y, x, z: float) -> tuple[np.ndarray, np.ndarray]:
        """Scene ``(xw, yw)`` at distance ``z`` seen by the centre view of micro-image centre ``(y, x)``."""
        s = self.centre_scale(z) * self.pix
        return (np.asarray(x) - self.pp[1]) * s, (np.asarray(y) - self.pp[0]) * s

    def decoded_to_raw(self, y, x) -> tuple[np.ndarray, np.ndarray]:
        """Raw ``(y, x)`` of decoded spatial pixel ``(y, x)`` (grid frame, origin lenslet (0, 0))."""
        gm = self.grid
        lx, ly = np.asarray(x, float) * self.spacing, np.asarray(y, float) * self.spacing
        cos, sin = math.cos(gm.rotation), math.sin(gm.rotation)
        return gm.offset_y + sin * lx + cos * ly, gm.offset_x + cos * lx - sin * ly

    def raw_to_decoded(self, y, x) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`decoded_to_raw`."""
        gm = self.grid
        dy, dx = np.asarray(y, float) - gm.offset_y, np.asarray(x, float) - gm.offset_x
        cos, sin = math.cos(gm.rotation), math.sin(gm.rotation)
        return (-sin * dx + cos * dy) / self.spacing, (cos * dx + sin * dy) / self.spacing

    def view_offset_raw(self, u: float, v: float) -> tuple[float, float]:
        """Raw ``(dy, dx)`` of view ``(u, v)``'s sample from its micro-image centre."""
        gm = self.grid
        ly, lx = u * self.steps[0], v * self.steps[1]
        cos, sin = math.cos(gm.rotation), math.sin(gm.rotation)
        return sin * lx + cos * ly, cos * lx - sin * ly

    def feature_size(self, z: float, pixels: float = 3.0) -> float:
        """Scene size (m) of ``pixels`` decoded pixels at distance ``z`` (centre view)."""
        return abs(self.centre_scale(z)) * self.pix * self.spacing * pixels

    def summary(self) -> dict:
        """JSON-serialisable derived values (for the ground truth)."""
        e = self.exit_pupil
        return {"lens_mla_distance_m": self.lens_mla, "mla_sensor_distance_m": self.mla_sensor,
                "stop_distance_m": self.stop, "exit_pupil_distance_m": None if math.isinf(e) else e,
                "telecentric": self.p_stop == 0, "micro_image_radius_px": self.mi_radius / self.pix,
                "principal_point_yx": list(self.pp), "lenslet_grid": self.grid.to_attrs(),
                "decode": {"n_views": self.camera.decode.n_views, "view_step_px_yx": list(self.steps),
                           "spacing_px": self.spacing, "shape_yx": list(self.decoded_shape)}}


@lru_cache(maxsize=16)
def optics(camera: CameraParams) -> Optics:
    """Derive the geometry of ``camera`` (cached; ``CameraParams`` is frozen)."""
    cam = camera
    f, z0 = cam.focal_length_m, cam.focus_distance_m
    lm = f * z0 / (z0 - f)
    e = cam.exit_pupil_distance_m
    stop = f if e is None else f * (e - lm) / (f + e - lm)
    p_s = 0.0 if e is None else 1.0 - stop / f
    b_s = (lm * p_s + stop) / cam.mla_sensor_distance_m
    g = b_s / (b_s + p_s)
    pix = cam.pixel_pitch_m
    pp = ((cam.height - 1) / 2 + cam.optical_centre_offset_m[1] / pix,
          (cam.width - 1) / 2 + cam.optical_centre_offset_m[0] / pix)
    grid = micro_image_grid(cam, g=g, pp=pp)
    n = cam.decode.n_views
    step_x = cam.decode.view_step_px or grid.pitch_x / (n + 1)
    steps = (step_x * grid.pitch_y / (grid.pitch_x * HEX_Y), step_x)
    spacing = cam.decode.spacing_px or grid.pitch_y
    shape = (max(1, math.ceil(grid.n_rows * grid.pitch_y / spacing - 1e-6)),
             max(1, math.ceil(grid.n_cols * grid.pitch_x / spacing - 1e-6)))
    return Optics(camera=cam, f=f, lens_mla=lm, mla_sensor=cam.mla_sensor_distance_m, stop=stop,
                  p_stop=p_s, b_stop=b_s, g=g, mi_radius=f / (2 * cam.f_number * b_s), pix=pix,
                  pp=pp, grid=grid, steps=steps, spacing=spacing, decoded_shape=shape)


def micro_image_grid(cam: CameraParams, *, g: float, pp: tuple[float, float]) -> GridModel:
    """The lattice of micro-image centres on the sensor, counted as LFToolbox counts them.

    The physical MLA has its lenslet (0, 0) of the reference at the frame centre plus
    ``mla_offset_m``; micro-image centres are the lenslet centres scaled by ``1/g`` about the
    principal point. The block is :func:`~lfgraph_plugins.lenslet.grid_model.lftoolbox_block`'s
    (``LFBuildLensletGridModel``'s first row / column and counts; the full Illum sensor: 434 × 541
    lenslets, 434 × 625 decoded views), so the camera's grid and an estimated one number the
    lenslets alike.
    """
    pix = cam.pixel_pitch_m
    pitch = cam.lens_pitch_m / pix / g
    pitch_y = pitch * HEX_Y * cam.mla_scale_y
    ref_x = (cam.width - 1) / 2 + cam.mla_offset_m[0] / pix
    ref_y = (cam.height - 1) / 2 + cam.mla_offset_m[1] / pix
    ref_x, ref_y = pp[1] + (ref_x - pp[1]) / g, pp[0] + (ref_y - pp[0]) / g
    base = GridModel(kind="hex", pitch_x=pitch, pitch_y=pitch_y, rotation=cam.mla_rotation,
                     offset_x=ref_x, offset_y=ref_y, hex_shift=cam.hex_shift, n_rows=1, n_cols=1)
    block = lftoolbox_block(base, (cam.height, cam.width))
    if block.n_rows < 2 or block.n_cols < 2:
        raise ValueError(f"sensor {cam.width}×{cam.height} px holds fewer than 2×2 {pitch:.2f}-px lenslets")
    return block


def camera_for_lenslets(n_rows: int, n_cols: int, base: CameraParams | None = None) -> CameraParams:
    """A camera like ``base`` whose sensor holds ``n_rows × n_cols`` lenslets (see :func:`micro_image_grid`).

    The sensor is a centred crop of ``base``'s (same pixels, optics and MLA); use it for small,
    fast frames (e.g. 40 × 60 lenslets).
    """
    base = base or CameraParams()
    if n_rows < 3 or n_cols < 3:
        raise ValueError(f"need at least 3×3 lenslets, got {n_rows}×{n_cols}")
    pitch = base.lens_pitch_m / base.pixel_pitch_m
    least = 2 * math.ceil(1.5 * pitch + 1)
    w = max(least, 2 * int((n_cols - 1) * pitch / 2))
    h = max(least, 2 * int((n_rows - 1) * pitch * HEX_Y / 2))
    for _ in range(400):
        cam = CameraParams.model_validate({**base.model_dump(), "width": w, "height": h})
        try:
            gm = optics(cam).grid
        except ValueError:  # too small for a 2×2 block yet
            w, h = w + 2, h + 2
            continue
        if gm.n_rows >= n_rows and gm.n_cols >= n_cols:
            return cam
        w += 2 if gm.n_cols < n_cols else 0
        h += 2 if gm.n_rows < n_rows else 0
    raise ValueError(f"could not size a sensor for {n_rows}×{n_cols} lenslets")
