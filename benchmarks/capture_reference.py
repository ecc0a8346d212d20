"""A plain OpenCV capture pipeline: the least work the whole-capture chain must do (bilinear).

Used by ``bench_capture.py`` as the CPU / wall baseline of one capture, run in its own process
(imports included, as for lfgraph's runs):

1. read the raw (uint16) from the source store and demosaic it (``cv2.cvtColor`` Bayer → RGB,
   OpenCV's bilinear demosaic);
2. one ``cv2.remap`` pass (bilinear; 15 calls, one per view row ``u``, so the maps stay small) of
   the raw into the 15×15 views: view ``(u, v)`` pixel ``(y, x)`` samples the raw at the centre
   of lenslet row ``y``, nearest lenslet column ``x / x_scale − hex shift``, plus the view's offset
   along the grid's axes (the decode's grid, view steps and ``x_scale``; a nearest-lenslet dehex);
3. the 13×13 inner views to float32, normalised by black / white level;
4. one distortion ``cv2.remap`` (bilinear; 13 calls, one per view row) of the 13×13 views with the
   exact source map of the pipeline's ``k1, k2``;
5. luma (``cv2.cvtColor``), then per ROI (three) and α (23) the ``cv2.warpAffine`` (bilinear,
   replicated borders) shift-sum of the 169 views over the ROI grown by the largest shift, its
   Tenengrad (``cv2.Sobel``) and the argmax α.

It writes nothing: the cost of storing the corrected light field is lfgraph's own.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path


def view_maps(grid: dict, decode: dict, iu: int, n_views: int):
    """``(map_x, map_y)`` float32 ``(n_rows, n_views·n_out)``: views ``(iu, 0…n_views−1)`` side by side."""
    import numpy as np

    n_rows, n_cols = int(grid["n_rows"]), int(grid["n_cols"])
    x_scale = float(decode["x_scale"])
    n_out = int(np.ceil(n_cols * x_scale - 1e-6))
    r = np.arange(n_rows)[:, None]
    shift = np.where(r % 2 == 1, float(grid["hex_shift"]), 0.0)
    c = np.clip(np.rint(np.arange(n_out)[None, :] / x_scale - shift), 0, n_cols - 1)
    lx, ly = (c + shift) * grid["pitch_x"], r * grid["pitch_y"] + 0.0 * c
    cos, sin = np.cos(grid["rotation"]), np.sin(grid["rotation"])
    cx = grid["offset_x"] + cos * lx - sin * ly
    cy = grid["offset_y"] + sin * lx + cos * ly
    h = (n_views - 1) / 2
    sy, sx = decode["view_step"]["y"], decode["view_step"]["x"]
    du = (iu - h) * sy
    mx = np.empty((n_rows, n_views * n_out), np.float32)
    my = np.empty_like(mx)
    for iv in range(n_views):
        dv = (iv - h) * sx
        mx[:, iv * n_out:(iv + 1) * n_out] = cx + cos * dv - sin * du
        my[:, iv * n_out:(iv + 1) * n_out] = cy + sin * dv + cos * du
    return mx, my


def distortion_maps(shape, k1: float, k2: float, n_views: int):
    """``(map_x, map_y)`` float32 of one row of ``n_views`` side-by-side views: each view's exact
    source positions (radial model about the view centre, radius unit half the diagonal), clipped to its tile."""
    import numpy as np

    ny, nx = shape
    yy, xx = np.mgrid[0:ny, 0:nx].astype(np.float64)
    cy, cx, r = (ny - 1) / 2, (nx - 1) / 2, 0.5 * np.hypot(ny, nx)
    rho2 = ((yy - cy) ** 2 + (xx - cx) ** 2) / r ** 2
    f = 1 + k1 * rho2 + k2 * rho2 ** 2
    sx = np.clip(cx + (xx - cx) * f, 0, nx - 1)
    sy = np.clip(cy + (yy - cy) * f, 0, ny - 1)
    mx = np.concatenate([sx + iv * nx for iv in range(n_views)], axis=1).astype(np.float32)
    my = np.concatenate([sy] * n_views, axis=1).astype(np.float32)
    return mx, my


def shift_sum_alpha(grey, views: int, shape, roi, alphas, reach: int):
    """Argmax α of the Tenengrad of the ROI refocused by ``cv2.warpAffine`` shift-sums, and the curve."""
    import cv2
    import numpy as np

    ny, nx = shape
    y0, y1, x0, x1 = roi
    wy0, wy1, wx0, wx1 = max(0, y0 - reach), min(ny, y1 + reach), max(0, x0 - reach), min(nx, x1 + reach)
    h, w = wy1 - wy0, wx1 - wx0
    offs = np.arange(views) - (views - 1) / 2
    tiles = [[np.ascontiguousarray(grey[iu * ny + wy0:iu * ny + wy1, iv * nx + wx0:iv * nx + wx1])
              for iv in range(views)] for iu in range(views)]
    curve = []
    for a in alphas:
        acc = np.zeros((h, w), np.float32)
        for iu, du in enumerate(offs):
            for iv, dv in enumerate(offs):
                m = np.array([[1, 0, -a * dv], [0, 1, -a * du]], np.float64)
                acc += cv2.warpAffine(tiles[iu][iv], m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        acc *= 1.0 / views ** 2
        gx = cv2.Sobel(acc, cv2.CV_32F, 1, 0)[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0]
        gy = cv2.Sobel(acc, cv2.CV_32F, 0, 1)[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0]
        curve.append(float(np.mean(gx * gx + gy * gy)))
    return float(alphas[int(np.argmax(curve))]), curve


def run(spec: dict) -> dict:
    """The reference pipeline on ``spec`` (source store, grid, decode attrs, ROIs, α, k1, k2)."""
    t0, c0 = time.perf_counter(), time.process_time()
    import cv2
    import numpy as np
    import zarr

    steps = {}

    def mark(name, t=[time.perf_counter(), time.process_time()]):
        steps[name] = (time.perf_counter() - t[0], time.process_time() - t[1])
        t[0], t[1] = time.perf_counter(), time.process_time()

    raw = np.asarray(zarr.open_group(spec["source_store"], mode="r")["raw"])
    rgb = cv2.cvtColor(raw, cv2.COLOR_BayerGR2RGB)
    mark("read + demosaic")
    grid, decode, nv = spec["grid"], spec["decode"], int(spec["n_views"])
    ny = int(grid["n_rows"])
    nx = int(np.ceil(int(grid["n_cols"]) * float(decode["x_scale"]) - 1e-6))
    views = np.empty((nv * ny, nv * nx, 3), np.uint16)
    for iu in range(nv):
        mx, my = view_maps(grid, decode, iu, nv)
        cv2.remap(rgb, mx, my, cv2.INTER_LINEAR, dst=views[iu * ny:(iu + 1) * ny], borderMode=cv2.BORDER_REPLICATE)
    mark("remap raw → 15×15 views")
    k = nv - 2
    inner = views[ny:(nv - 1) * ny, nx:(nv - 1) * nx].astype(np.float32)
    inner -= spec["black"]
    inner *= 1.0 / (spec["white"] - spec["black"])
    mark("13×13 views to float32")
    corrected = np.empty_like(inner)
    mx, my = distortion_maps((ny, nx), spec["k1"], spec["k2"], k)
    for iu in range(k):
        band = np.ascontiguousarray(inner[iu * ny:(iu + 1) * ny])
        cv2.remap(band, mx, my, cv2.INTER_LINEAR, dst=corrected[iu * ny:(iu + 1) * ny], borderMode=cv2.BORDER_REPLICATE)
    mark("distortion remap of 13×13 views")
    grey = cv2.cvtColor(corrected, cv2.COLOR_RGB2GRAY)
    alphas = np.asarray(spec["alphas"])
    reach = int(np.ceil(np.max(np.abs(alphas)) * (k - 1) / 2)) + 1
    found = {name: shift_sum_alpha(grey, k, (ny, nx), roi, alphas, reach)[0] for name, roi in spec["rois"].items()}
    mark("luma + shift-sums of 3 ROIs × 23 α")
    return {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "alpha_best": found,
            "steps": steps, "load": os.getloadavg()[0]}


def spec_for(capture: Path, *, k1: float, k2: float, n_alphas: int = 23) -> dict:
    """The reference's inputs from a capture's stored source and decode nodes (grid, view steps,
    levels, ROIs) with ``n_alphas`` α evenly over the paper's α interval."""
    import numpy as np
    import xarray as xr

    from lfgraph.params import PAPER_ALPHA

    src, dec = xr.open_zarr(capture / "source.zarr"), xr.open_zarr(capture / "decode.zarr")
    return {"source_store": str(capture / "source.zarr"), "source_seconds": src.attrs.get("lfgraph:seconds"),
            "grid": dec.attrs["lenslet_grid"],
            "decode": dec.attrs["decode"], "n_views": int(dec.sizes["u"]),
            "black": float(np.mean(src.attrs["black"])), "white": float(np.mean(src.attrs["white"])),
            "k1": k1, "k2": k2, "rois": src.attrs["rois"],
            "alphas": np.linspace(PAPER_ALPHA["start"], PAPER_ALPHA["stop"], n_alphas).tolist()}


def run_reference(spec_file: Path) -> dict:
    """One reference run in a fresh process."""
    import subprocess

    out = spec_file.with_suffix(".out.json")
    subprocess.run([sys.executable, __file__, str(spec_file), str(out)], check=True)
    return json.loads(out.read_text())


def copy_bandwidth(threads: int = 2, nbytes: int = 256 << 20, repeats: int = 3) -> float:
    """Bytes moved (read + written) per second by ``threads`` threads copying ``nbytes``, best of ``repeats``."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    src = np.ones(nbytes // 4, np.float32)
    dst = np.empty_like(src)
    parts = list(zip(np.array_split(src, threads), np.array_split(dst, threads)))
    best = float("inf")
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats):
            t = time.perf_counter()
            list(pool.map(lambda p: np.copyto(p[1], p[0]), parts))
            best = min(best, time.perf_counter() - t)
    return 2 * nbytes / best


def node_bytes(spec: dict) -> dict:
    """The bytes each node must at least move once (read its input, write its output), from the shapes."""
    import numpy as np

    ny = int(spec["grid"]["n_rows"])
    nx = int(np.ceil(int(spec["grid"]["n_cols"]) * float(spec["decode"]["x_scale"]) - 1e-6))
    n, k = int(spec["n_views"]), int(spec["n_views"]) - 2
    raw = 7728 * 5368 * 2
    lf = lambda views: views * ny * nx * (3 + 1) * 4  # noqa: E731 — float32 RGB + weight
    reach = int(np.ceil(np.max(np.abs(spec["alphas"])) * (k - 1) / 2)) + 1
    windows = sum((r[1] - r[0] + 2 * reach) * (r[3] - r[2] + 2 * reach) for r in spec["rois"].values())
    return {"decode": raw + lf(n * n), "vignetting": 2 * lf(k * k), "corrected": 2 * lf(k * k),
            "search": k * k * windows * 4 * 4}


def floors(spec: dict, runs: list[dict], label: str, threads: int = 2) -> None:
    """Print each node's median CPU against its memory floor: the bytes it must move ÷ the copy
    bandwidth measured now with ``threads`` threads, as CPU seconds (× ``threads``)."""
    from statistics import median

    bw = copy_bandwidth(threads)
    parts = []
    for node, nbytes in node_bytes(spec).items():
        cpu = median(r["times"].get(node, {}).get("total_cpu", 0.0) for r in runs)
        floor = threads * nbytes / bw
        parts.append(f"{node} {cpu:.2f} vs {floor:.2f} ({cpu / floor:.0f}×)")
    print(f"{label}: node CPU s vs memory floor CPU s (bytes moved once ÷ {bw / 1e9:.1f} GB/s copy bandwidth "
          f"measured now, {threads} threads): " + "; ".join(parts))


def compare(runs: dict, refs: list[dict], spec: dict | None = None) -> None:
    """Print lfgraph's whole-capture CPU and wall against the reference's (medians, same run)."""
    from statistics import median

    ref_cpu, ref_wall = median(r["cpu"] for r in refs), median(r["wall"] for r in refs)
    print(f"\nplain OpenCV reference: median of {len(refs)}: {ref_wall:.1f} s wall, {ref_cpu:.1f} s CPU "
          f"(load {median(r['load'] for r in refs):.1f}); per step CPU: "
          + "; ".join(f"{k} {median(r['steps'][k][1] for r in refs):.2f}" for k in refs[0]["steps"]))
    print(f"reference α (grid argmax): {refs[-1]['alpha_best']}")
    for mode, goal in (("warm", 1.0), ("cold", 1.3)):
        if mode not in runs:
            continue
        cpu = median(r["cpu_with_imports"] for r in runs[mode])
        wall = median(r["wall_with_imports"] for r in runs[mode])
        print(f"lfgraph {mode}: CPU {cpu:.1f} s = {cpu / ref_cpu:.2f}× the reference's (goal ≤ {goal:.1f}×); "
              f"wall {wall:.1f} s = {wall / ref_wall:.2f}×; α per ROI (grid, refined) {runs[mode][-1].get('alpha')}")
        if spec is not None:
            floors(spec, runs[mode], f"lfgraph {mode}")
    src, when = runs["first"]["times"].get("source", {}).get("total"), "first run"
    if not src and runs.get("source_seconds"):  # reused from an earlier render: its recorded wall
        src, when = runs["source_seconds"], "when it was rendered, as recorded in its store"
    if src:
        print(f"source node (render, {when}) wall {src:.1f} s = {src / ref_wall:.2f}× the reference's wall "
              f"(goal ≤ 1.0×)")


if __name__ == "__main__":
    result = run(json.loads(Path(sys.argv[1]).read_text()))
    Path(sys.argv[2]).write_text(json.dumps(result))
