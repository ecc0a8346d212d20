"""Kernel: the central sub-aperture view as a pinhole camera — the calibration truth in closed form.

The central view (``δ_rel = 0``) sees along the rays through the aperture-stop centre, a
distance ``s`` in front of the main lens (``s = f`` for the default image-space telecentric
stop: the front focal point). By :mod:`.optics`, its micro-image centre of a scene point
``(X, Y, Z)`` (lens frame) is at raw ``pp + X / (k_s·(Z − s)·pix)`` with
``k_s = d centre_scale / dZ`` (``1/f`` telecentric), and the decoded pixel is that raw point
rotated by ``−θ`` (the MLA rotation) about the decode grid's origin and divided by the decoded
spacing. So the central view is exactly a pinhole camera with

* projection centre ``O = (0, 0, s)`` in the lens frame, axes ``Rz(−θ)`` of the lens frame's
  (the decoded view's x right, y down): ``P_cal = Rz(−θ)·(P − O)``;
* ``fx = fy = 1 / (k_s·pix·spacing)`` decoded pixels (``f / (pix·spacing)`` telecentric:
  1085.5 px for the Illum defaults at f = 18.80 mm);
* principal point ``(cx, cy)`` = the decoded position of the raw principal point ``pp``;
* Brown radial distortion ``(k1, k2)`` (the camera's ``distortion``) in the focal-normalised
  coordinates ``x = X_cal/Z_cal``: ``x_d = x·(1 + k1 r² + k2 r⁴)``, pixel ``fx·x_d + cx`` —
  OpenCV's model, so a calibration estimates these numbers directly.

The renderer realises the distortion by bending every object-space ray about the stop plane:
its direction ``S`` (lateral metres per metre of depth, which for the central view is the
distorted normalised coordinate) becomes ``S·r_u/r_d`` with ``r_u`` the undistorted radius of
``r_d = |S|`` (Newton on ``r_u(1 + k1 r_u² + k2 r_u⁴) = r_d``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lfgraph_plugins.synthetic_camera.optics import Optics
from lfgraph_plugins.synthetic_camera.poses import rot_z


@dataclass(frozen=True)
class Pinhole:
    """The central view's pinhole model (decoded pixels; lens-frame metres)."""

    fx: float
    fy: float
    cx: float
    cy: float
    k1: float
    k2: float
    stop_m: float          # projection centre, in front of the lens
    rotation: np.ndarray   # lens frame → calibration frame, Rz(−θ)
    width: int
    height: int

    @property
    def camera_matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def to_camera(self, points_lens: np.ndarray) -> np.ndarray:
        """Lens-frame points ``(n, 3)`` → the calibration's camera frame (origin at the stop centre)."""
        return (np.asarray(points_lens, float) - np.array([0.0, 0.0, self.stop_m])) @ self.rotation.T

    def project(self, points_lens: np.ndarray) -> np.ndarray:
        """``(n, 2)`` decoded ``(x, y)`` pixels of lens-frame points (with the distortion)."""
        cam = self.to_camera(points_lens)
        x, y = cam[:, 0] / cam[:, 2], cam[:, 1] / cam[:, 2]
        f = distortion_factor(x * x + y * y, self.k1, self.k2)
        return np.column_stack([self.fx * x * f + self.cx, self.fy * y * f + self.cy])

    def ray(self, x_px: np.ndarray, y_px: np.ndarray) -> np.ndarray:
        """Unit rays (calibration frame) of decoded pixels, distortion undone."""
        xd, yd = (np.asarray(x_px, float) - self.cx) / self.fx, (np.asarray(y_px, float) - self.cy) / self.fy
        rd = np.hypot(xd, yd)
        scale = np.where(rd > 0, undistort_radius(rd, self.k1, self.k2) / np.where(rd > 0, rd, 1), 1.0)
        v = np.column_stack([xd * scale, yd * scale, np.ones_like(xd)])
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    def fov_deg(self) -> dict[str, float]:
        """True horizontal, vertical and diagonal FOV: angles between the rays through opposite image edges.

        Edges are the outer pixel borders (``x = −0.5`` and ``width − 0.5``) on the principal
        row / column; the diagonal is the mean over the two diagonals (corner to corner).
        """
        w, h = self.width, self.height
        def angle(a, b):
            ra, rb = self.ray(np.array([a[0]]), np.array([a[1]]))[0], self.ray(np.array([b[0]]), np.array([b[1]]))[0]
            return math.degrees(math.acos(min(1.0, float(ra @ rb))))
        x0, x1, y0, y1 = -0.5, w - 0.5, -0.5, h - 0.5
        return {"horizontal": angle((x0, self.cy), (x1, self.cy)), "vertical": angle((self.cx, y0), (self.cx, y1)),
                "diagonal": (angle((x0, y0), (x1, y1)) + angle((x1, y0), (x0, y1))) / 2}

    def to_attrs(self) -> dict:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "k1": self.k1, "k2": self.k2,
                "projection_centre_lens_frame_m": [0.0, 0.0, self.stop_m],
                "rotation_lens_to_camera": self.rotation.tolist(), "image_size": [self.width, self.height],
                "fov_deg": self.fov_deg()}


def central_pinhole(opt: Optics) -> Pinhole:
    """The pinhole model of ``opt``'s central decoded view (see the module docstring)."""
    k_s = opt.centre_scale(opt.stop + 1.0) - opt.centre_scale(opt.stop)
    f_px = 1.0 / (k_s * opt.pix * opt.spacing)
    cy, cx = opt.raw_to_decoded(opt.pp[0], opt.pp[1])
    k1, k2 = opt.camera.distortion
    ny, nx = opt.decoded_shape
    return Pinhole(float(f_px), float(f_px), float(cx), float(cy), float(k1), float(k2), float(opt.stop),
                   rot_z(-math.degrees(opt.grid.rotation)), int(nx), int(ny))


def distortion_factor(r2: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Brown's radial factor ``1 + k1 r² + k2 r⁴``."""
    return 1.0 + k1 * r2 + k2 * r2 * r2


def undistort_radius(rd: np.ndarray, k1: float, k2: float, *, iterations: int = 12) -> np.ndarray:
    """Solve ``r(1 + k1 r² + k2 r⁴) = rd`` for ``r`` (Newton from ``r = rd``)."""
    r = np.array(rd, float, copy=True)
    for _ in range(iterations):
        r2 = r * r
        g = r * (1 + k1 * r2 + k2 * r2 * r2) - rd
        dg = 1 + 3 * k1 * r2 + 5 * k2 * r2 * r2
        r = r - g / dg
    return r


def board_corners_local(spec, size: tuple[float, float]) -> np.ndarray:
    """``(cols−1)·(rows−1)`` inner-corner positions (local plane metres, row by row) of a checkerboard texture."""
    cols, rows = spec.squares
    sq = spec.feature_m
    i, j = np.meshgrid(np.arange(1, cols), np.arange(1, rows))
    return np.column_stack([(i.ravel() - cols / 2) * sq, (j.ravel() - rows / 2) * sq])


def plane_truth(pin: Pinhole, pose, *, spec=None, size=None) -> dict:
    """A posed plane in the calibration frame: rotation, centre (mm), distance, tilt; for a
    checkerboard also the OpenCV board pose (origin at the first inner corner, mm)."""
    rot = pin.rotation @ pose.rotation
    centre = pin.to_camera(pose.centre[None])[0] * 1000.0
    out = {"rotation": rot.tolist(), "centre_mm": centre.tolist(), "distance_mm": float(np.linalg.norm(centre)),
           "tilt_deg": float(np.degrees(np.arccos(min(1.0, abs(rot[2, 2])))))}
    if spec is not None and spec.kind == "checkerboard":
        local = board_corners_local(spec, size)
        origin = pin.to_camera(pose.to_lens(local[:1]))[0] * 1000.0
        out["board"] = {"pattern": [spec.squares[0] - 1, spec.squares[1] - 1], "square_mm": spec.feature_m * 1000.0,
                        "tvec_mm": origin.tolist(), "rotation": rot.tolist(),
                        "centre_mm": centre.tolist()}
    return out
