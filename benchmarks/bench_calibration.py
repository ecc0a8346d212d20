"""Benchmark: camera calibration on full-size synthetic Illum captures of poses the project never tuned on.

    python benchmarks/bench_calibration.py [--seed 7] [--poses 12] [--size full]

A seeded random pose set (``--seed``; the pipeline's development set is fixed in
``calibration-catalog.yaml``): boards 20–80 cm away, tilted up to 30° (combined), rolled ±10°,
offset across the frame, squares scaled with distance; the main lens distorted with the paper's
Table 1 k1 = −0.34, k2 = 0.64. Each pose is rendered as a raw ``.LFR`` (``synthetic-lytro``),
decoded with the true lenslet grid, its central-view corners found, and the group calibrated —
all through the engine (one Dask graph) in a temporary workdir.

Printed: the calibration against the closed-form truth (fx, fy within 1 %, principal point within
2 px, k1 within 10 %, reprojection RMS ≤ 0.3 px), each with pass / FAIL, and as the baseline
measured in the same run the same calibration from OpenCV's sector detector alone (no
``cornerSubPix`` refinement): the ratio of reprojection RMS baseline / ours. Wall time too.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

F_M, FX_FULL, K1, K2 = 0.0188, 1085.43, -0.34, 0.64


def random_poses(seed: int, n: int, width_px: int, height_px: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    zs = np.sort(rng.uniform(0.20, 0.80, n))
    for z in zs:
        while True:
            rx, ry = rng.uniform(-30, 30, 2)
            if math.degrees(math.acos(math.cos(math.radians(rx)) * math.cos(math.radians(ry)))) <= 30:
                break
        rz = rng.uniform(-10, 10)
        d = z - F_M
        sq = round(0.55 * width_px / FX_FULL * d / 10.5 * 1000 * 2) / 2 / 1000
        ox, oy = rng.uniform(-0.18, 0.18) * width_px, rng.uniform(-0.15, 0.15) * height_px
        out.append({"z": float(z), "rotation": [float(rx), float(ry), float(rz)], "square_m": sq,
                    "centre": [round(ox / FX_FULL * d, 5), round(oy / FX_FULL * d, 5)]})
    return out


def catalog(poses: list[dict], size) -> dict:
    sources = {}
    for i, p in enumerate(poses, start=1):
        sources[f"pose-{i:02d}"] = {
            "driver": "synthetic-lytro",
            "args": {"size": size, "true_grid": True, "ideal_lf": False, "seed": 1000 + i,
                     "camera": {"distortion": [K1, K2], "supersample": 1},
                     "scene": {"background": {"distance_m": 1.5}, "objects": [
                         {"name": "board", "distance_m": p["z"], "centre_m": p["centre"], "rotation_deg": p["rotation"],
                          "texture": {"kind": "checkerboard", "feature_m": p["square_m"], "contrast": 0.9}}]}},
            "metadata": {"board": {"pattern": [8, 6], "square_mm": p["square_m"] * 1000}}}
    return {"sources": sources}


PIPELINE = {
    "catalog": "catalog.yaml", "workdir": "work",
    "groups": {"poses": {"glob": "pose-*", "kind": "checkerboard-poses"}},
    "stages": {
        "decode": {"plugin": "lenslet-decode", "inputs": {"raw": "source"}, "params": {"n_views": 3}},
        "corners": {"plugin": "checkerboard-corners", "inputs": {"lf": "decode"}},
        "calibration": {"plugin": "camera-calibration", "group": "poses", "inputs": {"corners": "corners"}},
        "vs-truth": {"plugin": "calibration-vs-truth", "group": "poses",
                     "inputs": {"calibration": "calibration", "truth": "source"}}}}


def sector_only_rms(work: Path, names: list[str]) -> float:
    """The baseline: corners from findChessboardCornersSB alone, the same calibration."""
    import cv2
    import xarray as xr

    from lfgraph_plugins.calibration.corners import to_grey_u8
    from lfgraph_plugins.calibration.stage import central_view
    from lfgraph_plugins.calibration.zhang import calibrate

    boards, corners, size = [], [], None
    for n in names:
        img, _, _ = central_view(xr.open_zarr(work / n / "decode.zarr"))
        grey = to_grey_u8(img)
        flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
        ok, c = cv2.findChessboardCornersSB(grey, (8, 6), flags=flags)
        if not ok:
            continue
        ref = xr.open_zarr(work / n / "corners.zarr")
        boards.append(np.asarray(ref["board_mm"].values))
        c = c.reshape(-1, 2).astype(float)
        mine = np.asarray(ref["corners"].values)
        if np.linalg.norm(c[0] - mine[0]) > np.linalg.norm(c[-1] - mine[0]):
            c = c[::-1]
        corners.append(c)
        size = (grey.shape[1], grey.shape[0])
    return calibrate(boards, corners, size).rms


def ideal_path(poses: list[dict], size) -> tuple[dict, float, float]:
    """The same poses through the camera's ideal light field (3 × 3 views, no raw render or decode): fast."""
    from lfgraph_plugins.calibration.corners import board_points, find_corners
    from lfgraph_plugins.calibration.zhang import calibrate
    from lfgraph_plugins.synthetic_camera.ideal import ground_truth, ideal_light_field
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets
    from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, SceneParams

    base = CameraParams(distortion=(K1, K2), noise=False, decode=DecodeGrid(n_views=3))
    cam = base if size == "full" else camera_for_lenslets(int(size[0]), int(size[1]), base)
    boards, corners, truth = [], [], None
    for name, src in catalog(poses, size)["sources"].items():
        scene = SceneParams.model_validate(src["args"]["scene"])
        truth = ground_truth(cam, scene)
        c, _ = find_corners(ideal_light_field(cam, scene)[1, 1], (8, 6))
        corners.append(c)
        boards.append(board_points((8, 6), (src["metadata"]["board"]["square_mm"],) * 2))
    cv = truth["central_view"]
    cal = calibrate(boards, corners, tuple(cv["image_size"]))
    k = cal.camera_matrix
    est = {"fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2], "k1": cal.k1, "k2": cal.k2}
    return {n: (est[n], float(cv[n])) for n in est}, cal.rms, 0.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--poses", type=int, default=12)
    ap.add_argument("--size", default="full", help="'full' or ROWS,COLS of lenslets")
    ap.add_argument("--path", choices=("raw", "ideal"), default="raw",
                    help="raw: render .LFR, decode, corners (the engine); ideal: the camera's ideal central view")
    args = ap.parse_args(argv)
    import xarray as xr

    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import FAILED
    from lfgraph.plugins.loading import load_plugins

    size = "full" if args.size == "full" else [int(v) for v in args.size.split(",")]
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
    from lfgraph_plugins.synthetic_camera.params import CameraParams

    cam = CameraParams() if size == "full" else camera_for_lenslets(int(size[0]), int(size[1]))
    height, width = optics(cam).decoded_shape  # the central view's pixels
    poses = random_poses(args.seed, args.poses, width, height)
    if args.path == "ideal":
        start = time.perf_counter()
        pairs, rms, _ = ideal_path(poses, size)
        wall = time.perf_counter() - start
        est = {n: e for n, (e, _) in pairs.items()}
        tru = {n: t for n, (_, t) in pairs.items()}
        err = {n: est[n] - tru[n] for n in est}
        rel = {n: err[n] / tru[n] for n in est}
        return report(args, est, tru, err, rel, rms, wall, None, None)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "catalog.yaml").write_text(json.dumps(catalog(poses, size)))
        (root / "pipeline.yaml").write_text(json.dumps(PIPELINE))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            registry = load_plugins().registry
        start = time.perf_counter()
        results = run_plan(compile_pipeline(root / "pipeline.yaml", registry), progress=False)
        wall = time.perf_counter() - start
        failed = [r for r in results if r.status == FAILED]
        for r in failed:
            print(f"FAILED {r.capture}/{r.node}: {r.error}")
        if failed:
            return 1
        vs = xr.open_zarr(root / "work" / "_groups" / "poses" / "vs-truth.zarr")
        err = {str(k): float(v) for k, v in zip(vs["parameter"].values, vs["error"].values)}
        rel = {str(k): float(v) for k, v in zip(vs["parameter"].values, vs["relative_error"].values)}
        est = {str(k): float(v) for k, v in zip(vs["parameter"].values, vs["estimate"].values)}
        tru = {str(k): float(v) for k, v in zip(vs["parameter"].values, vs["truth"].values)}
        rms = float(vs["rms"])
        base = sector_only_rms(root / "work", [f"pose-{i:02d}" for i in range(1, args.poses + 1)])
    return report(args, est, tru, err, rel, rms, wall, base, vs)


def report(args, est, tru, err, rel, rms, wall, base, vs) -> int:
    checks = [("fx", abs(rel["fx"]) <= 0.01, f"{100 * rel['fx']:+.3f} %", "≤ 1 %"),
              ("fy", abs(rel["fy"]) <= 0.01, f"{100 * rel['fy']:+.3f} %", "≤ 1 %"),
              ("cx", abs(err["cx"]) <= 2, f"{err['cx']:+.2f} px", "≤ 2 px"),
              ("cy", abs(err["cy"]) <= 2, f"{err['cy']:+.2f} px", "≤ 2 px"),
              ("k1", abs(rel["k1"]) <= 0.10, f"{100 * rel['k1']:+.1f} %", "≤ 10 %"),
              ("k2", True, f"{100 * rel['k2']:+.1f} %", "(no target)"),
              ("RMS", rms <= 0.3, f"{rms:.3f} px", "≤ 0.3 px")]
    print(f"calibration of {args.poses} unseen poses (seed {args.seed}, size {args.size}, path {args.path}), "
          f"wall {wall:.0f} s")
    for name, ok, text, target in checks:
        extra = f" (estimate {est[name]:.4f}, truth {tru[name]:.4f})" if name in est else ""
        print(f"  {name:4s} {text:>12s}  target {target:10s} {'pass' if ok else 'FAIL'}{extra}")
    if vs is not None:
        print(f"  board centres within {float(vs['centre_error_mm'].max()):.2f} mm, tilts within "
              f"{float(np.abs(vs['tilt_error_deg']).max()):.2f}°")
    if base is not None:
        print(f"baseline (sector detector alone): RMS {base:.3f} px; ratio baseline / ours = {base / rms:.2f}")
    return 0 if all(ok for _, ok, _, _ in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
