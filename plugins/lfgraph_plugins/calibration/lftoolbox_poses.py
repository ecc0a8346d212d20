"""Kernel: compare calibrated board poses with an LFToolbox ``CalInfo.json`` (``LFCalRefine`` output).

LFToolbox stores per pose ``EstCamPosesV = [t (m), Rodrigues r]``: the board → camera transform
(``LFCalDispEstPoses`` draws the camera at ``[R t]⁻¹``), with the board's corners at
``(i·s_x, j·s_y, 0)``, ``i < ExpectedCheckerSize(1)``, ``j < ExpectedCheckerSize(2)``, spacing
``ExpectedCheckerSpacing_m`` (``LFModCalTargetChecker``). Poses are in the order of
``CalOptions.FileList``.

Its camera model (a 4-D ray model, Dansereau et al. 2013) places the camera centre elsewhere on
the optical axis than a pinhole fit to the central view, so distances are compared after one
common offset ``d`` along the axis: ``d = mean(z_ref − z_ours)`` over the poses; the residual per
pose is ``|c_ours + d·ẑ| − |c_ref|``. The tilt (angle of the board normal to the optical axis)
needs no offset.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

FILE_SUFFIX = "__CheckerCorners.mat"


@dataclass(frozen=True)
class ReferencePoses:
    """The poses of a CalInfo.json, in mm and degrees."""

    names: list[str]          # FileList stems, e.g. "raw10"
    centres_mm: np.ndarray    # (n, 3) board-grid centres in the camera frame
    tilts_deg: np.ndarray     # (n,)
    pattern: tuple[int, int]
    spacing_mm: tuple[float, float]


def read_calinfo(path: str | Path) -> ReferencePoses:
    """Read the poses of an LFToolbox ``CalInfo.json``.

    Raises
    ------
    ValueError
        When the file is not JSON or lacks ``EstCamPosesV`` / ``CalOptions`` (naming the file).
    """
    path = Path(path)
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        poses = np.asarray(info["EstCamPosesV"], float)
        opts = info["CalOptions"]
        files = list(opts["FileList"])
        size = tuple(int(v) for v in opts["ExpectedCheckerSize"])
        spacing = tuple(1000.0 * float(v) for v in opts["ExpectedCheckerSpacing_m"])
    except FileNotFoundError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not an LFToolbox CalInfo.json with EstCamPosesV and CalOptions "
                         f"({type(exc).__name__}: {exc})") from None
    if poses.ndim != 2 or poses.shape[1] != 6 or len(files) != len(poses):
        raise ValueError(f"{path}: EstCamPosesV is {poses.shape}, expected ({len(files)}, 6) for the FileList")
    grid_centre = np.array([(size[0] - 1) * spacing[0] / 2, (size[1] - 1) * spacing[1] / 2, 0.0])
    centres, tilts = [], []
    for row in poses:
        rot, _ = cv2.Rodrigues(row[3:])
        centres.append(rot @ grid_centre + 1000.0 * row[:3])
        tilts.append(np.degrees(np.arccos(min(1.0, abs(rot[2, 2])))))
    names = [f[:-len(FILE_SUFFIX)] if f.endswith(FILE_SUFFIX) else Path(f).stem for f in files]
    return ReferencePoses(names, np.asarray(centres), np.asarray(tilts), size, spacing)


@dataclass(frozen=True)
class PoseComparison:
    """Per pose: distances (mm) and tilts (°) of both, their differences, and the common offset."""

    offset_mm: float
    distance_mm: np.ndarray
    reference_distance_mm: np.ndarray
    distance_diff_mm: np.ndarray
    tilt_deg: np.ndarray
    reference_tilt_deg: np.ndarray
    tilt_diff_deg: np.ndarray


def compare_poses(centres_mm: np.ndarray, tilts_deg: np.ndarray, ref: ReferencePoses,
                  order: list[int]) -> PoseComparison:
    """Compare ours (``centres_mm[k]``, ``tilts_deg[k]`` for reference pose ``order[k]``) with ``ref``.

    Parameters
    ----------
    centres_mm : numpy.ndarray
        ``(n, 3)`` our board-grid centres, camera frame.
    tilts_deg : numpy.ndarray
        ``(n,)`` our board tilts.
    ref : ReferencePoses
        From :func:`read_calinfo`.
    order : list of int
        Index into ``ref`` of each of our poses.
    """
    rc = ref.centres_mm[order]
    offset = float(np.mean(rc[:, 2] - centres_mm[:, 2]))
    shifted = centres_mm + np.array([0.0, 0.0, offset])
    dist, rdist = np.linalg.norm(shifted, axis=1), np.linalg.norm(rc, axis=1)
    rt = ref.tilts_deg[order]
    return PoseComparison(offset, dist, rdist, dist - rdist, np.asarray(tilts_deg, float), rt,
                          np.asarray(tilts_deg, float) - rt)
