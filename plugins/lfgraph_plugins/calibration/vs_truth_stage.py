"""Stage ``calibration-vs-truth``: a calibration against the synthetic camera's closed-form truth, with targets.

The truth is each pose capture's ``ground_truth`` attrs (``central_view``: the pinhole model of
the decoded central view, :mod:`lfgraph_plugins.synthetic_camera.pinhole`; per object the board's
pose). The targets default to the calibration benchmark's (``benchmarks/bench_calibration.py``):
fx, fy within 1 %, the principal point within 2 px, k1 within 10 %, reprojection RMS ≤ 0.3 px.
"""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage

POSES_KIND = "checkerboard-poses"
PARAMETERS = ("fx", "fy", "cx", "cy", "k1", "k2")
RELATIVE = ("fx", "fy", "k1", "k2")  # judged by the relative error; cx, cy by the error in px


class VsTruthParams(Params):
    focal_rel: Annotated[float, Field(gt=0, description="target |relative error| of fx and fy")] = 0.01
    principal_px: Annotated[float, Field(gt=0, description="target |error| of cx and cy (px)")] = 2.0
    k1_rel: Annotated[float, Field(gt=0, description="target |relative error| of k1")] = 0.10
    k2_rel: Annotated[float | None, Field(gt=0, description="target |relative error| of k2; null: none")] = None
    rms_px: Annotated[float, Field(gt=0, description="target reprojection RMS (px)")] = 0.3


def tolerances(params: VsTruthParams) -> np.ndarray:
    """Per parameter of :data:`PARAMETERS` its tolerance (NaN: no target)."""
    k2 = np.nan if params.k2_rel is None else params.k2_rel
    return np.array([params.focal_rel, params.focal_rel, params.principal_px, params.principal_px, params.k1_rel, k2])


def judge(estimate: np.ndarray, truth: np.ndarray, tolerance: np.ndarray) -> dict[str, np.ndarray]:
    """Errors of ``estimate`` against ``truth`` (both in :data:`PARAMETERS` order) and whether each meets its target.

    ``met`` compares ``|relative error|`` for fx, fy, k1, k2 and ``|error|`` (px) for cx, cy with
    ``tolerance``; a parameter without a target (NaN) counts as met.
    """
    error = estimate - truth
    relative = np.where(truth != 0, error / np.where(truth != 0, truth, 1), np.nan)
    judged = np.array([abs(relative[i]) if n in RELATIVE else abs(error[i]) for i, n in enumerate(PARAMETERS)])
    met = np.where(np.isnan(tolerance), True, judged <= np.nan_to_num(tolerance, nan=np.inf))
    return {"error": error, "relative_error": relative, "met": met.astype(bool)}


class CalibrationVsTruth(Stage):
    id = "calibration-vs-truth"
    version = "2"
    description = ("A calibration against the synthetic camera's closed-form truth (attrs ground_truth.central_view and "
                   "each pose's board): estimate, truth, error of fx, fy, cx, cy, k1, k2, each with its target and "
                   "whether it is met (fx, fy ≤ 1 %, principal point ≤ 2 px, k1 ≤ 10 %, RMS ≤ 0.3 px by default), "
                   "and per pose the board centre and tilt errors.")
    metadata_keys = ()
    Params = VsTruthParams
    inputs = ("calibration", "truth")
    group_stage = True
    group_kinds = (POSES_KIND,)

    def run(self, inputs, params, ctx):
        cal = inputs["calibration"]
        truths = {p: _ground_truth(p, ds) for p, ds in inputs["truth"].items()}
        poses = [str(p) for p in cal["pose"].values]
        cv = truths[poses[0]]["central_view"]
        k = cal["camera_matrix"].values
        k1, k2 = (float(v) for v in cal["distortion"].values)
        est = {"fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2], "k1": k1, "k2": k2}
        true = np.array([float(cv[n]) for n in PARAMETERS])
        estv = np.array([float(est[n]) for n in PARAMETERS])
        tol = tolerances(params)
        res = judge(estv, true, tol)
        rms = float(cal["rms"])
        centre_true = np.array([_board(truths[p])["centre_mm"] for p in poses])
        tilt_true = np.array([truths[p]["objects"][_board_name(truths[p])]["pose"]["tilt_deg"] for p in poses])
        centre_est = np.asarray(cal["board_centre_mm"].values)
        return xr.Dataset(
            {"estimate": ("parameter", estv), "truth": ("parameter", true), "error": ("parameter", res["error"]),
             "relative_error": ("parameter", res["relative_error"]), "tolerance": ("parameter", tol),
             "met": ("parameter", res["met"]),
             "centre_error_mm": ("pose", np.linalg.norm(centre_est - centre_true, axis=1)),
             "distance_error_mm": ("pose", np.linalg.norm(centre_est, axis=1) - np.linalg.norm(centre_true, axis=1)),
             "tilt_error_deg": ("pose", np.asarray(cal["tilt_deg"].values) - tilt_true),
             "rms": ((), rms), "rms_target": ((), params.rms_px), "rms_met": ((), rms <= params.rms_px),
             "all_met": ((), bool(res["met"].all() and rms <= params.rms_px))},
            coords={"parameter": list(PARAMETERS), "pose": poses},
            attrs={"truth": "ground_truth.central_view (closed form, synthetic_camera/pinhole.py) and each pose's board",
                   "image_size": list(cv["image_size"]),
                   "targets": "met: |relative_error| ≤ tolerance for fx, fy, k1, k2; |error| ≤ tolerance (px) for cx, "
                              "cy; tolerance NaN = no target; rms ≤ rms_target"})

    def summarize(self, ds, ctx):
        e = {str(n): float(v) for n, v in zip(ds["parameter"].values, ds["relative_error"].values)}
        d = {str(n): float(v) for n, v in zip(ds["parameter"].values, ds["error"].values)}
        failed = [str(n) for n, m in zip(ds["parameter"].values, ds["met"].values) if not m]
        failed += [] if bool(ds["rms_met"]) else ["rms"]
        w, h = ds.attrs.get("image_size", ["?", "?"])
        return [f"vs truth ({w}×{h} central view): fx {100 * e['fx']:+.2f} %, fy {100 * e['fy']:+.2f} %, "
                f"cx {d['cx']:+.2f} px, cy {d['cy']:+.2f} px, k1 {100 * e['k1']:+.1f} %, k2 {100 * e['k2']:+.1f} %; "
                f"RMS {float(ds['rms']):.3f} px — " + ("every target met" if not failed else
                                                       "targets missed: " + ", ".join(failed)),
                f"board centres within {float(ds['centre_error_mm'].max()):.2f} mm, tilts within "
                f"{float(np.abs(ds['tilt_error_deg']).max()):.2f}°"]


def _ground_truth(capture: str, ds: xr.Dataset) -> dict:
    from lfgraph.model import ATTR_GROUND_TRUTH

    gt = ds.attrs.get(ATTR_GROUND_TRUTH)
    gt = json.loads(gt) if isinstance(gt, str) else gt
    if not gt or "central_view" not in gt:
        raise ValueError(f"capture {capture}: no synthetic ground truth (attrs ground_truth.central_view)")
    return gt


def _board_name(truth: dict) -> str:
    for name, obj in truth["objects"].items():
        if "board" in obj.get("pose", {}):
            return name
    raise ValueError("the capture's ground truth has no checkerboard object")


def _board(truth: dict) -> dict:
    return truth["objects"][_board_name(truth)]["pose"]["board"]
