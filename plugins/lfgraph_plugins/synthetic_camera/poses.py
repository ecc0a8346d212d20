"""Kernel: poses of the synthetic camera's planes — object rotations and the camera's yaw.

Frames (all right-handed, metres): the **lens frame** has its origin at the main lens, x to the
right and y down as seen in the decoded views, z forward along the optical axis; the scene's
``distance_m`` is a z in it. The **world frame** is the lens frame of the camera at yaw 0. A
camera yawed by ψ (turned to the right for ψ > 0) about the vertical axis through the central
view's projection centre ``O = (0, 0, s)`` (the aperture-stop centre, ``s`` in front of the
lens; :mod:`.pinhole`) sees a world point ``P_w`` at ``P = Ry(−ψ)·(P_w − O) + O``, where
``Ry(a) = [[cos a, 0, sin a], [0, 1, 0], [−sin a, 0, cos a]]``.

An object's rotation ``(rx, ry, rz)`` (degrees) is ``R = Rz(rz)·Ry(ry)·Rx(rx)`` about its own
centre: it maps the object's local axes (x right, y down, normal ẑ away from the camera) to the
world frame, so a local point ``(a, b, 0)`` is at ``C + R·(a, b, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def rot_x(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def rot_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def object_rotation(rotation_deg: tuple[float, float, float]) -> np.ndarray:
    """``Rz(rz)·Ry(ry)·Rx(rx)`` of ``(rx, ry, rz)`` degrees."""
    rx, ry, rz = rotation_deg
    return rot_z(rz) @ rot_y(ry) @ rot_x(rx)


@dataclass(frozen=True)
class PlanePose:
    """A plane in the lens frame of the (yawed) camera: local (a, b) → ``centre + R·(a, b, 0)``."""

    rotation: np.ndarray   # (3, 3) local → lens frame
    centre: np.ndarray     # (3,) lens frame, m

    @property
    def normal(self) -> np.ndarray:
        return self.rotation[:, 2]

    def corners(self, size: tuple[float, float]) -> np.ndarray:
        """``(4, 3)`` corners of a ``size = (w, h)`` rectangle centred on the pose."""
        w, h = size
        local = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [-w / 2, h / 2, 0], [w / 2, h / 2, 0]])
        return self.centre + local @ self.rotation.T

    def to_lens(self, local_xy: np.ndarray) -> np.ndarray:
        """``(n, 3)`` lens-frame points of local ``(n, 2)`` plane coordinates."""
        pts = np.column_stack([local_xy, np.zeros(len(local_xy))])
        return self.centre + pts @ self.rotation.T


def camera_pose(rotation_w: np.ndarray, centre_w: np.ndarray, *, yaw_deg: float, stop_m: float) -> PlanePose:
    """The world pose ``(R_w, C_w)`` as the camera yawed by ``yaw_deg`` sees it (see the module docstring)."""
    turn = rot_y(-yaw_deg)
    origin = np.array([0.0, 0.0, stop_m])
    return PlanePose(turn @ rotation_w, turn @ (np.asarray(centre_w, float) - origin) + origin)


def is_identity(rotation: np.ndarray) -> bool:
    return bool(np.array_equal(rotation, np.eye(3)))


def ray_plane(origin: np.ndarray, direction: np.ndarray, pose: PlanePose) -> np.ndarray:
    """Points where rays ``origin + t·direction`` (``(n, 3)``) meet the plane (NaN where parallel or behind)."""
    n = pose.normal
    denom = direction @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((pose.centre - origin) @ n) / denom
    t = np.where((np.abs(denom) > 1e-12) & (t > 0), t, np.nan)
    return origin + t[:, None] * direction
