"""Kernel: Zhang's planar calibration (OpenCV ``calibrateCameraExtended``) with Brown k1, k2.

Model (OpenCV's, the seed paper's eqs. 14–17): a board point ``P`` (mm) maps to camera
coordinates ``X = R·P + t``; ``x = X/Z, y = Y/Z``, ``r² = x² + y²``;
``x_d = x·(1 + k1·r² + k2·r⁴)`` (same for y); pixel ``(u, v) = (fx·x_d + cx, fy·y_d + cy)``.
So k1, k2 are in **focal-normalised** coordinates (radius unit ``fx`` pixels, centre
``(cx, cy)``). Tangential terms and k3 are fixed at zero (Brown's radial model, as the paper).

Before fitting, the evidence is judged (:mod:`.evidence`), each problem refused with a message
naming the poses: too few poses for the unknowns, duplicate poses (identical images or
homographies), boards that are all (nearly) fronto-parallel — then Zhang's constraints do not
fix the focal length (a plane parallel to the image only tells ``f/Z``) — and normal equations
too ill-conditioned for the tilts to separate focal length from distance. After fitting, every
quantity's reported standard deviation is the larger of OpenCV's residual-based one and the
leave-one-pose-out (jackknife) spread, and a focal length more uncertain than
``max_focal_rel_std`` is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lfgraph_plugins.calibration import evidence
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
    intrinsics_std: np.ndarray      # (6,) fx, fy, cx, cy, k1, k2: the reported (larger) standard deviation
    residuals: list[np.ndarray]     # per pose (m, 2) observed − projected (px)
    fit_std: np.ndarray             # (6,) OpenCV's residual-based standard deviation
    jackknife_std: np.ndarray       # (6,) leave-one-pose-out standard deviation
    distance_std: np.ndarray        # (n,) leave-one-pose-out standard deviation of each board-centre distance
    condition: float                # σ₁ / σ₅ of Zhang's normal equations (evidence.normal_condition)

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
              max_focal_rel_std: float = 0.10) -> Calibration:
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
        Refuse a result whose reported focal-length standard deviation (the larger of OpenCV's
        and the leave-one-pose-out one) exceeds this fraction of fx.

    Raises
    ------
    CalibrationError
        Too few or duplicate poses, all boards fronto-parallel, ill-conditioned normal
        equations, an unobservable / failed fit, or a focal length more uncertain than allowed.
    """
    n = len(boards)
    names = list(names) if names is not None else [f"pose {i}" for i in range(n)]
    condition = check_evidence(boards, corners, image_size, names)
    rms, k, dist, rv, tv, std, per_view = _fit(boards, corners, image_size, fix_aspect_ratio, names)
    fx = float(k[0, 0])
    if not (np.isfinite(fx) and fx > 0 and np.isfinite(std[0])) or std[0] > max_focal_rel_std * fx:
        raise CalibrationError(f"the focal length is not observable from {', '.join(names)}: fx = {fx:.1f} ± "
                               f"{std[0]:.1f} px (add poses with the board tilted)")
    full = np.r_[k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist[0], dist[1], _distances(boards, rv, tv)]
    jack = evidence.jackknife_std(_leave_one_out(boards, corners, image_size, fix_aspect_ratio, full))
    reported = np.maximum(std, jack[:6])
    if not reported[0] <= max_focal_rel_std * fx:
        raise CalibrationError(
            f"the poses {', '.join(names)} do not determine the focal length: fx = {fx:.1f} ± {reported[0]:.1f} px "
            f"({100 * reported[0] / fx:.0f} %, leave-one-pose-out spread; OpenCV's residual-based ± {std[0]:.1f} px), "
            f"more than max_focal_rel_std {100 * max_focal_rel_std:g} %: add poses with the board tilted 20–40° "
            f"about different axes")
    residuals = []
    for b, c, r, t in zip(boards, corners, rv, tv):
        proj, _ = cv2.projectPoints(np.asarray(b, np.float32), r, t, k, np.r_[dist, 0.0, 0.0, 0.0])
        residuals.append(np.asarray(c, float) - proj.reshape(-1, 2))
    return Calibration(camera_matrix=np.asarray(k, float), k1=float(dist[0]), k2=float(dist[1]), rvecs=rv, tvecs=tv,
                       rms=float(rms), pose_rms=per_view, intrinsics_std=reported, residuals=residuals,
                       fit_std=std, jackknife_std=jack[:6], distance_std=jack[6:], condition=condition)


def check_evidence(boards, corners, image_size, names: list[str]) -> float:
    """Refuse too few, duplicate, fronto-parallel or ill-conditioned poses; return the condition."""
    n = len(boards)
    if n < MIN_POSES:
        raise CalibrationError(f"{n} pose(s) ({', '.join(names) or 'none'}): calibrating fx, fy, cx, cy, k1, k2 "
                               f"needs at least {MIN_POSES} views of the board")
    dups = evidence.duplicate_groups(boards, corners, names)
    if dups:
        raise CalibrationError(
            "duplicate poses: " + "; ".join(", ".join(g) for g in dups)
            + f" show the board in the same place (their corners or homographies agree within "
              f"{evidence.DUPLICATE_RMS_PX} px RMS: identical images, or a board that was not moved); they add no "
              f"evidence — keep one of each and add distinct poses")
    shortening = [foreshortening(b, c) for b, c in zip(boards, corners)]
    if max(shortening) < MIN_FORESHORTENING:
        raise CalibrationError(
            "every board is (nearly) fronto-parallel — the focal length is not observable: foreshortening "
            + ", ".join(f"{nm} {100 * s:.2f}%" for nm, s in zip(names, shortening))
            + f" (need at least one pose tilted so its board foreshortens by ≥ {100 * MIN_FORESHORTENING:.0f}%)")
    condition = evidence.normal_condition(boards, corners, image_size)
    if not condition <= evidence.MAX_CONDITION:
        tilts = ", ".join(f"{nm} {100 * s:.1f}%" for nm, s in zip(names, shortening))
        raise CalibrationError(
            f"the poses {', '.join(names)} do not separate focal length from distance: Zhang's normal equations have "
            f"condition {condition:.0f} (at most {evidence.MAX_CONDITION:.0f}); foreshortening {tilts}: add poses "
            f"with the board tilted 20–40° about different axes")
    return condition


def _fit(boards, corners, image_size, fix_aspect_ratio: bool, names: list[str]):
    """OpenCV's fit: ``(rms, K, (k1, k2), rvecs, tvecs, std (6,), per-pose rms)``."""
    flags = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3
    k0 = None
    if fix_aspect_ratio:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
        k0 = np.eye(3)
    obj = [np.asarray(b, np.float32) for b in boards]
    img = [np.asarray(c, np.float32).reshape(-1, 1, 2) for c in corners]
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    try:
        rms, k, dist, rvecs, tvecs, std_int, _, per_view = cv2.calibrateCameraExtended(
            obj, img, tuple(int(s) for s in image_size), k0, None, flags=flags, criteria=crit)
    except cv2.error as exc:
        raise CalibrationError(f"OpenCV calibrateCamera failed on {', '.join(names)}: {exc.err}") from None
    n = len(boards)
    std = np.asarray(std_int, float).ravel()[:6]
    return (float(rms), np.asarray(k, float), np.asarray(dist, float).ravel()[:2],
            np.asarray(rvecs, float).reshape(n, 3), np.asarray(tvecs, float).reshape(n, 3), std,
            np.asarray(per_view, float).ravel())


def _distances(boards, rvecs, tvecs) -> np.ndarray:
    return np.asarray([np.linalg.norm(cv2.Rodrigues(r)[0] @ np.asarray(b, float).mean(axis=0) + t)
                       for b, r, t in zip(boards, rvecs, tvecs)])


def _leave_one_out(boards, corners, image_size, fix_aspect_ratio: bool, full: np.ndarray) -> np.ndarray:
    """Row ``i``: fx, fy, cx, cy, k1, k2 and every pose's distance from the fit without pose ``i``
    (pose ``i`` itself placed by ``solvePnP`` with that fit's camera); NaN where the rest fail."""
    n = len(boards)
    rows = np.full((n, len(full)), np.nan)
    for i in range(n):
        keep = [j for j in range(n) if j != i]
        try:
            _, k, dist, _, _, _, _ = _fit([boards[j] for j in keep], [corners[j] for j in keep], image_size,
                                          fix_aspect_ratio, [])
        except CalibrationError:
            continue
        d = np.r_[dist, 0.0, 0.0, 0.0]
        dists = []
        for b, c in zip(boards, corners):
            ok, r, t = cv2.solvePnP(np.asarray(b, np.float32), np.asarray(c, np.float32).reshape(-1, 1, 2), k, d)
            dists.append(np.linalg.norm(cv2.Rodrigues(r)[0] @ np.asarray(b, float).mean(axis=0) + t.ravel())
                         if ok else np.nan)
        rows[i] = np.r_[k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist[0], dist[1], dists]
    return rows
