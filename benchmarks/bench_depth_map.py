"""Benchmark: per-pixel α maps on the real HCI 4D ``antinous`` scene (9×9×512×512×3).

    python benchmarks/bench_depth_map.py [--runs 3] [--no-buddha]

Both methods get the same input: the light field and its focal stack at α = −3.2 : 0.1 : 3.4
(the scene's range, ground-truth α = −HCI disparity from −2.69 to 3.13).

* ``depth-map``: :func:`lfgraph_plugins.depth.estimate.estimate_alpha_map` — angular variance
  (occlusion-aware) + defocus cost, semi-global aggregation, sub-step parabola, weighted median;
* ``dff``: the plain per-pixel depth from focus — argmax over α of the focal stack's Tenengrad
  (7×7 window), the same parabola refinement (:func:`tenengrad_argmax_depth`).

Printed, as the HCI 4D toolkit computes them (15-pixel border left out): BadPix0.07 (% of pixels
with |α − α_gt| > 0.07), BadPix0.03, MSE × 100; median wall time of ``--runs`` runs (the focal
stack not included: it is an input), the CPU time of all threads (on a shared machine the wall
time is inflated by other jobs; CPU time / 2 is what 2 idle cores would take) with the load
average, and the peak RSS above the loaded light field + stack.

Second scene (``--no-buddha`` skips it), so that the defaults are not fitted to one scene: HCI
2013 ``buddha`` (9×9×768×768, α −1.9 : 0.1 : 1.2). Its ground truth (SOURCES.md) is only an
8-bit, half-resolution rendering of the disparity with undocumented scale and offset, so each
method's α map is area-averaged 2×2 to 384×384 and an affine map grey level → α is fitted to it
by least squares (refitted 5 times on the pixels within max(0.07, 3 × median |residual|) of the
line: 2 parameters over ~136,000 pixels, each method gets its own best fit); BadPix and MSE are
those of the residual, an 8-pixel (half-resolution) border left out. One run, accuracy only.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time

import numpy as np

BORDER = 15
ALPHA = (-3.2, 3.4, 0.1)
BUDDHA_ALPHA = (-1.9, 1.2, 0.1)
BUDDHA_BORDER = 8  # of the half-resolution ground truth


def scores(est: np.ndarray, gt: np.ndarray, *, rows: slice = slice(None)) -> dict[str, float]:
    """BadPix0.07, BadPix0.03 (%) and MSE×100 of ``est`` against ``gt`` without the border."""
    err = (est - gt)[BORDER:-BORDER, BORDER:-BORDER][rows]
    return {
        "badpix007": float((np.abs(err) > 0.07).mean() * 100),
        "badpix003": float((np.abs(err) > 0.03).mean() * 100),
        "mse100": float((err**2).mean() * 100),
    }


def affine_fit_scores(est: np.ndarray, grey: np.ndarray) -> dict[str, float]:
    """Scores of ``est`` (full resolution) against an 8-bit half-resolution disparity rendering.

    ``est`` is area-averaged to ``grey``'s shape; α ≈ a·grey + b is fitted by least squares,
    refitted on the pixels within max(0.07, 3 × median |residual|) (5 times).
    """
    import cv2

    small = cv2.resize(est.astype(np.float32), grey.shape[::-1], interpolation=cv2.INTER_AREA)
    b = BUDDHA_BORDER
    y = small[b:-b, b:-b].ravel().astype(np.float64)
    g = grey[b:-b, b:-b].ravel().astype(np.float64)
    design = np.c_[g, np.ones_like(g)]
    keep = np.ones(g.size, bool)
    for _ in range(5):
        coef, *_ = np.linalg.lstsq(design[keep], y[keep], rcond=None)
        res = y - design @ coef
        keep = np.abs(res) < max(0.07, 3 * np.median(np.abs(res)))
    return {
        "badpix007": float((np.abs(res) > 0.07).mean() * 100),
        "badpix003": float((np.abs(res) > 0.03).mean() * 100),
        "mse100": float((res**2).mean() * 100),
        "slope": float(coef[0]),
    }


def buddha() -> None:
    """Print the second scene's figures (see the module docstring)."""
    from pathlib import Path

    import cv2

    from lfgraph.plugins.stage import StageContext
    from lfgraph.testing import SHARED_DATA_ENV, shared_data_root

    os.environ.setdefault(SHARED_DATA_ENV, str(Path(__file__).resolve().parents[1].parent / "shared" / "data"))
    from lfgraph_plugins.depth.estimate import estimate_alpha_map
    from lfgraph_plugins.depth.focus import tenengrad_argmax_depth
    from lfgraph_plugins.readers.stage import ViewFolderReader
    from lfgraph_plugins.refocus.shift_sum import focal_stack

    folder = shared_data_root() / "hci2013_buddha"
    if not folder.exists():
        print(f"buddha skipped: {folder} not found")
        return
    reader = ViewFolderReader()
    params = reader.Params(path=str(folder), pattern="{row}_{col}.png", views=[9, 9])
    ds = reader.run({}, params, StageContext(capture="buddha", node="source", artifact_dir=Path("unused")))
    lf = ds["lf"].values.astype(np.float32)
    u, v = ds["u"].values, ds["v"].values
    grey = cv2.imread(str(folder / "buddha_gt.png"), cv2.IMREAD_UNCHANGED)
    alphas = np.round(np.arange(BUDDHA_ALPHA[0], BUDDHA_ALPHA[1] + BUDDHA_ALPHA[2] / 2, BUDDHA_ALPHA[2]), 6)
    stack, _ = focal_stack(lf, alphas=alphas, u=u, v=v)
    ours, _ = estimate_alpha_map(lf, stack, alphas=alphas, u=u, v=v)
    results = {"depth-map": affine_fit_scores(ours, grey), "dff": affine_fit_scores(tenengrad_argmax_depth(stack, alphas), grey)}
    print(f"\nHCI 2013 buddha {lf.shape}, α {BUDDHA_ALPHA[0]}:{BUDDHA_ALPHA[2]}:{BUDDHA_ALPHA[1]} ({alphas.size}); "
          f"against the 8-bit half-resolution ground truth after a per-method affine fit, {BUDDHA_BORDER}-px border")
    print(f"{'method':<11}{'BadPix0.07 %':>14}{'BadPix0.03 %':>14}{'MSE×100':>10}{'α per grey level':>18}")
    for name, r in results.items():
        print(f"{name:<11}{r['badpix007']:>14.2f}{r['badpix003']:>14.2f}{r['mse100']:>10.3f}{r['slope']:>18.5f}")


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--no-buddha", action="store_true", help="skip the second scene (HCI 2013 buddha)")
    args = ap.parse_args(argv)

    from pathlib import Path

    from lfgraph.testing import SHARED_DATA_ENV, shared_data_root

    os.environ.setdefault(SHARED_DATA_ENV, str(Path(__file__).resolve().parents[1].parent / "shared" / "data"))
    from lfgraph_plugins.depth.estimate import estimate_alpha_map
    from lfgraph_plugins.depth.focus import tenengrad_argmax_depth
    from lfgraph_plugins.readers.hci4d import load_hci4d
    from lfgraph_plugins.refocus.shift_sum import focal_stack

    folder = shared_data_root() / "hci4d_antinous"
    if not folder.exists():
        print(f"skipped: {folder} not found", file=sys.stderr)
        return 1
    ds = load_hci4d(folder)
    lf = ds["lf"].values
    gt = ds["gt_alpha"].values
    u, v = ds["u"].values, ds["v"].values
    alphas = np.round(np.arange(ALPHA[0], ALPHA[1] + ALPHA[2] / 2, ALPHA[2]), 6)
    stack, _ = focal_stack(lf, alphas=alphas, u=u, v=v)
    # warm the numba caches on a crop so compile time is not timed
    estimate_alpha_map(lf[:, :, :24, :24], stack[:, :24, :24], alphas=alphas, u=u, v=v)
    base_rss = _rss()

    times = {"depth-map": [], "dff": []}
    cpu = []
    for _ in range(args.runs):
        t, c = time.perf_counter(), time.process_time()
        ours, conf = estimate_alpha_map(lf, stack, alphas=alphas, u=u, v=v)
        times["depth-map"].append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        t = time.perf_counter()
        dff = tenengrad_argmax_depth(stack, alphas)
        times["dff"].append(time.perf_counter() - t)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base_rss

    print(f"HCI antinous {lf.shape}, α {ALPHA[0]}:{ALPHA[2]}:{ALPHA[1]} ({alphas.size}), {BORDER}-px border left out")
    print(f"{'method':<11}{'BadPix0.07 %':>14}{'BadPix0.03 %':>14}{'MSE×100':>10}{'median s':>10}")
    results = {"depth-map": scores(ours, gt), "dff": scores(dff, gt)}
    for name, r in results.items():
        print(f"{name:<11}{r['badpix007']:>14.2f}{r['badpix003']:>14.2f}{r['mse100']:>10.2f}{np.median(times[name]):>10.2f}")
    ratio = results["dff"]["badpix007"] / results["depth-map"]["badpix007"]
    print(f"BadPix0.07 of dff / depth-map: ×{ratio:.2f}; MSE×100 ratio ×{results['dff']['mse100'] / results['depth-map']['mse100']:.2f}")
    floor = scores(ours, gt, rows=slice(0, 440 - BORDER))
    print(f"depth-map without the glossy floor (rows ≥ 440): BadPix0.07 {floor['badpix007']:.2f} %, MSE×100 {floor['mse100']:.2f}")
    err = np.abs(ours - gt)[BORDER:-BORDER, BORDER:-BORDER]
    c = conf[BORDER:-BORDER, BORDER:-BORDER]
    high = c >= np.median(c)
    print(f"confidence: BadPix0.07 in the more confident half {(err[high] > 0.07).mean() * 100:.2f} %, "
          f"in the other half {(err[~high] > 0.07).mean() * 100:.2f} %")
    load = os.getloadavg()[0]
    print(f"depth-map CPU time (all threads) median {np.median(cpu):.2f} s = {np.median(cpu) / 2:.2f} s per core of 2 "
          f"(wall on 2 idle cores ≈ that); load average during the run {load:.1f}")
    print(f"peak RSS above light field + stack: {peak / 2**30:.2f} GiB; cores: {os.cpu_count()}")
    if not args.no_buddha:
        buddha()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
