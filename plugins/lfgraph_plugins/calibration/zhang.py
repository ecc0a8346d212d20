"""Kernel: Zhang's planar calibration (OpenCV ``calibrateCameraExtended``) with Brown k1, k2.

Model (OpenCV's, the seed paper's eqs. 14–17): a board point ``P`` (mm) maps to camera
coordinates ``X = R·P + t``; ``x = X/Z, y = Y/Z``, ``r² = x² + y²``;
``x_d = x·(1 + k1·r² + k2·r⁴)`` (same for y); pixel ``(u, v) = (fx·x_d + cx, fy·y_d + cy)``.
So k1, k2 are in **focal-normalised** coordinates (radius unit ``fx`` pixels, centre
``(cx, cy)``). Tangential terms and k3 are fixed at zero (Brown's radial model, as the paper).

Before fitting, two degeneracies are caught with a message naming the poses: too few poses for
the unknowns, and boards that are all (nearly) fronto-parallel — then Zhang's constraints do
not fix the focal length (a plane parallel to the image only tells ``f/Z``). After fitting, a
focal length whose standard deviation exceeds ``max_focal_rel_std`` is refused as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lfgraph_plugins.calibration.limits import MIN_POSES

#: A pose whose board foreshortens by less than this across its extent counts as fronto-parallel.
MIN_FORESHORTENING = 0.01


class CalibrationError(ValueError):
    """The poses cannot determine the camera (too few, degenerate, or the fit failed)."""


@dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate` (lengths in the board's unit, mm)."""

    camera_matrix: np.ndarray       # (3, 3)
    k1: float
    k2: float
    rvecs: np.ndarray               # (n, 3) Rodrigues vectors, board → camera
    tvecs: np.ndarray               # (n, 3)
    rms: float                      # overall reprojection RMS (px)
    pose_rms: np.ndarray            # (n,)
    intrinsics_std: np.ndarray      # (6,) fx, fy, cx, cy, k1, k2
    residuals: list[np.ndarray]     # per pose (m, 2) observed − projected (px)

    def board_centres(self, boards: list[np.ndarray]) -> np.ndarray:
        """``(n, 3)`` camera coordinates of the centre of each pose's corner grid."""
        out = []
        for rvec, tvec, pts in zip(self.rvecs, self.tvecs, boards):
            rot, _ = cv2.Rodrigues(rvec)
            out.append(rot @ pts.mean(axis=0) + tvec)
        return np.asarray(out)

    def tilts_deg(self) -> np.ndarray:
        """Angle (degrees) between each board's normal and the optical axis."""
        return np.asarray([board_tilt_deg(cv2.Rodrigues(r)[0]) for r in self.rvecs])


def board_tilt_deg(rotation: np.ndarray) -> float:
    """Angle between the board normal ``R·ẑ`` and the optical axis, in [0°, 90°]."""
    return float(np.degrees(np.arccos(min(1.0, abs(float(rotation[2, 2]))))))


def foreshortening(board: np.ndarray, corners: np.ndarray) -> float:
    """How much the image scale changes across a board: ``max w / min w − 1`` of its homography.

    ``w = h31·X + h32·Y + h33`` over the board's corners, ``H`` mapping board mm to pixels. It is
    ``≈ extent·tan(tilt)/distance``: 0 for a fronto-parallel board.
    """
    h, _ = cv2.findHomography(board[:, :2], corners, 0)
    if h is None:
        return 0.0
    w = board[:, 0] * h[2, 0] + board[:, 1] * h[2, 1] + h[2, 2]
    w = np.abs(w)
    return float(w.max() / w.min() - 1.0)


def calibrate(boards: list[np.ndarray], corners: list[np.ndarray], image_size: tuple[int, int], *,
              names: list[str] | None = None, fix_aspect_ratio: bool = False,
              max_focal_rel_std: float = 0.05) -> Calibration:
    """Calibrate a pinhole camera with radial k1, k2 from views of a planar board.

    Parameters
    ----------
    boards : list of numpy.ndarray
        Per pose, ``(m, 3)`` board points (mm, z = 0).
    corners : list of numpy.ndarray
        Per pose, ``(m, 2)`` detected ``(x, y)`` pixels of those points.
    image_size : (int, int)
        ``(width, height)`` in pixels.
    names : list of str, keyword-only, optional
        Pose names for messages (the capture names).
    fix_aspect_ratio : bool, keyword-only
        Fit one focal length (``fx = fy``).
    max_focal_rel_std : float, keyword-only
        Refuse a result whose focal-length standard deviation exceeds this fraction.

    Raises
    ------
    CalibrationError
        Too few poses, all boards fronto-parallel, or an unobservable / failed fit.
    """
    n = len(boards)
    names = list(names) if names is not None else [f"pose {i}" for i in range(n)]
    if n < MIN_POSES:
        raise CalibrationError(f"{n} pose(s) ({', '.join(names) or 'none'}): calibrating fx, fy, cx, cy, k1, k2 "
                               f"needs at least {MIN_POSES} views of the board")
    shortening = [foreshortening(b, c) for b, c in zip(boards, corners)]
    if max(shortening) < MIN_FORESHORTENING:
        raise CalibrationError(
            "every board is (nearly) fronto-parallel — the focal length is not observable: foreshortening "
            + ", ".join(f"{nm} {100 * s:.2f}%" for nm, s in zip(names, shortening))
            + f" (need at least one pose tilted so its board foreshortens by ≥ {100 * MIN_FORESHORTENING:.0f}%)")
    flags = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3
    k0 = None
    if fix_aspect_ratio:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
        k0 = np.eye(3)
    obj = [b.astype(np.float32) for b in boards]
    img = [c.astype(np.float32).reshape(-1, 1, 2) for c in corners]
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    try:
        rms, k, dist, rvecs, tvecs, std_int, _, per_view = cv2.calibrateCameraExtended(
            obj, img, tuple(int(s) for s in image_size), k0, None, flags=flags, criteria=crit)
    except cv2.error as exc:
        raise CalibrationError(f"OpenCV calibrateCamera failed on {', '.join(names)}: {exc.err}") from None
    std = np.asarray(std_int, float).ravel()
    fx, fy = float(k[0, 0]), float(k[1, 1])
    if not (np.isfinite(fx) and fx > 0 and np.isfinite(std[0])) or std[0] > max_focal_rel_std * fx:
        raise CalibrationError(f"the focal length is not observable from {', '.join(names)}: fx = {fx:.1f} ± "
                               f"{std[0]:.1f} px (add poses with the board tilted)")
    rv = np.asarray(rvecs, float).reshape(n, 3)
    tv = np.asarray(tvecs, float).reshape(n, 3)
    residuals = []
    for b, c, r, t in zip(obj, corners, rv, tv):
        proj, _ = cv2.projectPoints(b, r, t, k, dist)
        residuals.append(np.asarray(c, float) - proj.reshape(-1, 2))
    d = np.asarray(dist, float).ravel()
    return Calibration(camera_matrix=np.asarray(k, float), k1=float(d[0]), k2=float(d[1]), rvecs=rv, tvecs=tv,
                       rms=float(rms), pose_rms=np.asarray(per_view, float).ravel(),
                       intrinsics_std=np.asarray([std[0], std[1], std[2], std[3], std[4], std[5]]),
                       residuals=residuals)
