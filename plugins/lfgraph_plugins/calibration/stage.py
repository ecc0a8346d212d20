"""Stages ``checkerboard-corners`` (per capture) and ``camera-calibration`` (a group of poses), §3.1."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import LF_VAR, check_light_field, json_attr
from lfgraph_plugins.calibration.limits import MIN_POSES  # the kernels (OpenCV) load when a stage runs

XY, XYZ = ["x", "y"], ["x", "y", "z"]
POSES_KIND = "checkerboard-poses"


def central_view(ds: xr.Dataset) -> tuple[np.ndarray, float, float]:
    """``(image (y, x, channel), u, v)`` of the view nearest the optical centre (first of ties)."""
    check_light_field(ds)
    u, v = ds["u"].values, ds["v"].values
    iu, iv = int(np.argmin(np.abs(u))), int(np.argmin(np.abs(v)))
    return np.asarray(ds[LF_VAR].isel(u=iu, v=iv).values, np.float64), float(u[iu]), float(v[iv])


class CornersParams(Params):
    pattern: Annotated[tuple[int, int] | None, Field(
        description="inner corners [cols, rows] (9 × 7 squares → [8, 6]); null: metadata board.pattern or [8, 6]")] = None
    square_mm: Annotated[float | tuple[float, float] | None, Field(
        description="square size in mm, or [along the columns (x), along the rows (y)]; null: metadata "
                    "board.square_mm or 20")] = None


def board_geometry(params: CornersParams, metadata) -> tuple[tuple[int, int], tuple[float, float]]:
    """Pattern and square size: the params, else the capture's metadata ``board``, else 8 × 6 of 20 mm."""
    board = (metadata or {}).get("board") or {}
    pattern = params.pattern or tuple(board.get("pattern", (8, 6)))
    square = params.square_mm if params.square_mm is not None else board.get("square_mm", 20.0)
    return (int(pattern[0]), int(pattern[1])), _pair(square)


def _pair(value) -> tuple[float, float]:
    return (float(value), float(value)) if isinstance(value, (int, float)) else (float(value[0]), float(value[1]))


class CheckerboardCorners(Stage):
    id = "checkerboard-corners"
    version = "1"
    metadata_keys = ("board",)  # pattern / square size when the params leave them null
    description = ("Sub-pixel inner corners of a checkerboard in the central sub-aperture view (§3.1): corners(corner, "
                   "xy) px and their board coordinates board_mm(corner, xyz); a clear error naming the capture when "
                   "the board is not found.")
    Params = CornersParams
    inputs = ("lf",)
    outputs = {"corners": ("corner", "xy"), "board_mm": ("corner", "xyz")}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.corners import BoardNotFound, board_points, find_corners, grid_spacing_px

        image, u, v = central_view(inputs["lf"])
        pattern, square = board_geometry(params, ctx.metadata)
        try:
            corners, method = find_corners(image, pattern)
        except BoardNotFound as exc:
            raise BoardNotFound(f"capture {ctx.capture}: central view (u={u:g}, v={v:g}): {exc}") from None
        ny, nx = image.shape[:2]
        spacing = grid_spacing_px(corners, pattern)
        return xr.Dataset(
            {"corners": (("corner", "xy"), corners), "board_mm": (("corner", "xyz"), board_points(pattern, square))},
            coords={"corner": np.arange(len(corners)), "xy": XY, "xyz": XYZ},
            attrs={"image_size": [nx, ny], "pattern": list(pattern), "square_mm": list(square),
                   "detector": method, "view_uv": [u, v], "spacing_px": list(spacing)})

    def summarize(self, ds, ctx):
        cols, rows = ds.attrs["pattern"]
        sx, sy = ds.attrs["spacing_px"]
        return [f"{cols}×{rows} corners ({ds.attrs['detector']}), spacing {sx:.2f} × {sy:.2f} px"]


class CalibrationParams(Params):
    fix_aspect_ratio: Annotated[bool, Field(description="fit one focal length (fx = fy)")] = False
    max_focal_rel_std: Annotated[float, Field(gt=0, le=1, description=(
        "refuse a fit whose focal length is this uncertain (reported standard deviation / fx: the larger of "
        "OpenCV's and the leave-one-pose-out spread; the nine real F01 poses give 5.8 %)"))] = 0.10


class CameraCalibration(Stage):
    id = "camera-calibration"
    version = "1"
    metadata_keys = ()
    description = ("Zhang's planar calibration (OpenCV calibrateCamera) over a group of checkerboard poses (§3.1, "
                   "Table 1): camera_matrix, distortion k1, k2 (focal-normalised), per pose rvec, tvec (mm), "
                   "reprojection_rms, board_centre_mm, tilt_deg.")
    Params = CalibrationParams
    inputs = ("corners",)
    group_stage = True
    group_kinds = (POSES_KIND,)
    min_members = MIN_POSES
    outputs = {"camera_matrix": ("row", "col"), "distortion": ("coefficient",), "rvec": ("pose", "xyz"),
               "tvec": ("pose", "xyz"), "reprojection_rms": ("pose",), "board_centre_mm": ("pose", "xyz")}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.zhang import calibrate

        found = inputs["corners"]
        poses = list(found)
        sizes = {tuple(found[p].attrs["image_size"]) for p in poses}
        if len(sizes) != 1:
            raise ValueError(f"group {ctx.group}: the poses' central views differ in size: "
                             + ", ".join(f"{p} {found[p].attrs['image_size']}" for p in poses))
        boards = [np.asarray(found[p]["board_mm"].values, float) for p in poses]
        corners = [np.asarray(found[p]["corners"].values, float) for p in poses]
        cal = calibrate(boards, corners, sizes.pop(), names=poses, fix_aspect_ratio=params.fix_aspect_ratio,
                        max_focal_rel_std=params.max_focal_rel_std)
        return calibration_dataset(cal, poses, boards, image_size=list(found[poses[0]].attrs["image_size"]))

    def summarize(self, ds, ctx):
        k = ds["camera_matrix"].values
        k1, k2 = ds["distortion"].values
        sd = ds["intrinsics_std"].values
        return [f"fx {k[0, 0]:.1f} ± {sd[0]:.1f} fy {k[1, 1]:.1f} ± {sd[1]:.1f} cx {k[0, 2]:.1f} ± {sd[2]:.1f} "
                f"cy {k[1, 2]:.1f} ± {sd[3]:.1f} px (leave-one-pose-out), k1 {k1:.4f} k2 {k2:.4f}, "
                f"RMS {float(ds['rms']):.3f} px over {ds.sizes['pose']} poses"]

    def table(self, ds, ctx):
        return {p: {"distance_mm": float(ds["distance_mm"].sel(pose=p)),
                    "distance_std_mm": float(ds["distance_std_mm"].sel(pose=p)),
                    "tilt_deg": float(ds["tilt_deg"].sel(pose=p)),
                    "reprojection_rms": float(ds["reprojection_rms"].sel(pose=p))} for p in ds["pose"].values}


def calibration_dataset(cal, poses: list[str], boards: list[np.ndarray], *, image_size: list[int]) -> xr.Dataset:
    """The store of a calibration: intrinsics, distortion, per-pose extrinsics and errors."""
    import cv2

    centres = cal.board_centres(boards)
    std = cal.intrinsics_std
    return xr.Dataset(
        {
            "camera_matrix": (("row", "col"), cal.camera_matrix),
            "distortion": (("coefficient",), np.array([cal.k1, cal.k2])),
            "intrinsics_std": (("parameter",), std),
            "intrinsics_fit_std": (("parameter",), cal.fit_std),
            "intrinsics_jackknife_std": (("parameter",), cal.jackknife_std),
            "distance_std_mm": (("pose",), cal.distance_std),
            "rvec": (("pose", "xyz"), cal.rvecs),
            "tvec": (("pose", "xyz"), cal.tvecs),
            "rotation": (("pose", "row", "col"), np.stack([cv2.Rodrigues(r)[0] for r in cal.rvecs])),
            "reprojection_rms": (("pose",), cal.pose_rms),
            "board_centre_mm": (("pose", "xyz"), centres),
            "distance_mm": (("pose",), np.linalg.norm(centres, axis=1)),
            "tilt_deg": (("pose",), cal.tilts_deg()),
            "rms": ((), cal.rms),
        },
        coords={"pose": poses, "xyz": XYZ, "row": [0, 1, 2], "col": [0, 1, 2], "coefficient": ["k1", "k2"],
                "parameter": ["fx", "fy", "cx", "cy", "k1", "k2"]},
        attrs={"image_size": image_size, "units": "pixels; lengths mm; rvec Rodrigues (board → camera)",
               "distortion_model": "OpenCV/Brown radial, focal-normalised: x_d = x (1 + k1 r^2 + k2 r^4), r^2 = x^2 + y^2, "
                                   "x = X/Z; pixel = fx x_d + cx",
               "uncertainty": "intrinsics_std / distance_std_mm: the larger of OpenCV's residual-based standard "
                              "deviation (intrinsics_fit_std) and the leave-one-pose-out jackknife "
                              "(intrinsics_jackknife_std)",
               "calibration": json_attr({"fx": cal.camera_matrix[0, 0], "fy": cal.camera_matrix[1, 1],
                                         "cx": cal.camera_matrix[0, 2], "cy": cal.camera_matrix[1, 2],
                                         "k1": cal.k1, "k2": cal.k2, "rms_px": cal.rms,
                                         "normal_condition": cal.condition,
                                         "std": dict(zip(("fx", "fy", "cx", "cy", "k1", "k2"), std.tolist()))})})


class LFToolboxParams(Params):
    calinfo: Annotated[str, Field(description="LFToolbox CalInfo.json (relative: the catalog's folder)")]
    metadata_key: Annotated[str, Field(description="member metadata naming its CalOptions.FileList entry "
                                                   "(e.g. raw10)")] = "lftoolbox_pose"


class LFToolboxPoseComparison(Stage):
    id = "lftoolbox-pose-comparison"
    version = "1"
    metadata_keys = None  # the member metadata key it reads is a parameter (metadata_key)
    description = ("Per pose, the distance to the board centre (after one common offset along the optical axis) and the "
                   "board tilt of a camera-calibration against an LFToolbox CalInfo.json.")
    Params = LFToolboxParams
    inputs = ("calibration",)
    group_stage = True
    group_kinds = (POSES_KIND,)

    def source_files(self, params, ctx):
        return [_resolve(params.calinfo, ctx)]

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.lftoolbox_poses import compare_poses, read_calinfo

        cal = inputs["calibration"]
        path = _resolve(params.calinfo, ctx)
        ref = read_calinfo(path)
        poses = [str(p) for p in cal["pose"].values]
        order = []
        for p in poses:
            stem = (ctx.member_metadata.get(p) or {}).get(params.metadata_key)
            if stem not in ref.names:
                raise ValueError(f"capture {p}: metadata {params.metadata_key}={stem!r} names no pose of {path} "
                                 f"(FileList: {', '.join(ref.names)})")
            order.append(ref.names.index(stem))
        cmp = compare_poses(np.asarray(cal["board_centre_mm"].values), np.asarray(cal["tilt_deg"].values), ref, order)
        return xr.Dataset(
            {"distance_mm": ("pose", cmp.distance_mm), "reference_distance_mm": ("pose", cmp.reference_distance_mm),
             "distance_diff_mm": ("pose", cmp.distance_diff_mm), "tilt_deg": ("pose", cmp.tilt_deg),
             "reference_tilt_deg": ("pose", cmp.reference_tilt_deg), "tilt_diff_deg": ("pose", cmp.tilt_diff_deg),
             "offset_mm": ((), cmp.offset_mm),
             "reference_pose": ("pose", [ref.names[i] for i in order])},
            coords={"pose": poses},
            attrs={"reference": str(path), "method": "distance after one common offset along the optical axis "
                                                     "(mean z difference); tilt = angle of the board normal to the axis"})

    def summarize(self, ds, ctx):
        return [f"vs LFToolbox: common axial offset {float(ds['offset_mm']):+.2f} mm; max |Δdistance| "
                f"{float(np.abs(ds['distance_diff_mm']).max()):.2f} mm, max |Δtilt| "
                f"{float(np.abs(ds['tilt_diff_deg']).max()):.2f}° over {ds.sizes['pose']} poses"]

    def table(self, ds, ctx):
        return {p: {"distance_diff_mm": float(ds["distance_diff_mm"].sel(pose=p)),
                    "tilt_diff_deg": float(ds["tilt_diff_deg"].sel(pose=p))} for p in ds["pose"].values}


def _resolve(path: str, ctx):
    from pathlib import Path

    p = Path(path).expanduser()
    return p if p.is_absolute() else Path(ctx.catalog_dir) / p
