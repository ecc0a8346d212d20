"""Benchmark: lenslet grid estimation on the full 3280×3280 Lytro F01 raw JPEGs.

Run ``python benchmarks/bench_lenslet.py [--runs 3]``. Prints, per image, the accuracy of the
fitted grid and of the detected centres against Tao et al.'s integer centre table
(``image_cords.mat``, 1-based → −1), the table's origin in the estimated grid, then the median
time of ``--runs`` runs on IMG_2 against a baseline measured in the same run (integer local
maxima of the smoothed image: the candidate step alone, no sub-pixel refinement, no model),
and the peak memory of one estimate in a subprocess (``ru_maxrss``). ``--illum`` adds a full-size
(5368×7728) synthetic Illum white image rendered from the real Illum metadata's grid: its
accuracy, then wall and process CPU time of ``--runs`` estimates, each in a fresh process, with
the baseline timed in the same processes, the load average, and the cost of a grid-database hit;
``--before DIR`` times another checkout interleaved with this one (ratios this / before).

    python benchmarks/bench_lenslet.py --illum --illum-only --before /tmp/before   # ≈ 2 min
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import scipy.io
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
#: The checkout whose code is timed (``--before`` runs children with another one).
TREE = Path(os.environ.get("LFGRAPH_BENCH_TREE", ROOT))
sys.path[:0] = [str(TREE / "plugins"), str(TREE)]

from lfgraph.testing import SHARED_DATA_ENV, shared_data_root  # noqa: E402
from lfgraph_plugins.lenslet import lattice, spots  # noqa: E402
from lfgraph_plugins.lenslet.estimate import estimate_grid  # noqa: E402
from lfgraph_plugins.lenslet.filters import as_grey, debayer_smooth, smooth_large  # noqa: E402
from lfgraph_plugins.lenslet.lytro_mla import grid_from_lytro_metadata  # noqa: E402
from lfgraph_plugins.lenslet.white_render import render_white  # noqa: E402

os.environ.setdefault(SHARED_DATA_ENV, str(ROOT.parent / "shared" / "data"))  # this repository's layout
F01 = shared_data_root() / "raw_tao2013_lytroF01_lenslet_jpeg"


def baseline(img: np.ndarray) -> np.ndarray:
    """Integer spot peaks (what a detector without sub-pixel refinement or a model gives)."""
    grey = debayer_smooth(as_grey(img))
    pitch = lattice.estimate_basis(grey).pitch
    flat = grey / np.maximum(smooth_large(grey, 1.5 * pitch), 1e-6)
    cand, _ = spots.find_candidates(flat, grey, pitch=pitch, sigma=pitch / 4)
    return cand.astype(np.float64)


def rms_vs(table: np.ndarray, pts: np.ndarray, cap: float = 3.0) -> tuple[float, int]:
    d, _ = cKDTree(table).query(pts, distance_upper_bound=cap)
    ok = np.isfinite(d)
    return float(np.sqrt(np.mean(d[ok] ** 2))), int(ok.sum())


def peak_memory_mb(image: str) -> float:
    code = (
        "import sys, cv2; sys.path.insert(0, %r);"
        "from lfgraph_plugins.lenslet.estimate import estimate_grid;"
        "estimate_grid(cv2.imread(%r, 0))" % (str(ROOT / "plugins"), image)
    )
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-c", code], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(before, after) / 1024.0


def _illum_child(white: str, result: str) -> None:
    """One timed estimate in a fresh process (numba cache loaded first): wall, process CPU, load."""
    import json

    white_img = np.load(white)
    estimate_grid(white_img[:1024, :1024])  # load the compiled kernels from numba's cache
    t, c = time.perf_counter(), time.process_time()
    est = estimate_grid(white_img)
    doc = {"wall": time.perf_counter() - t, "cpu": time.process_time() - c, "load": os.getloadavg()[0],
           "attrs": est.attrs(), "centres": est.centres.tolist() if len(est.centres) < 10 else None}
    t, c = time.perf_counter(), time.process_time()
    baseline(white_img)
    doc.update(base_wall=time.perf_counter() - t, base_cpu=time.process_time() - c)
    Path(result).write_text(json.dumps(doc))


def illum_full(runs: int, before: Path | None) -> None:
    """Full-sensor synthetic Illum white image: recovery of the metadata grid, time (fresh processes)."""
    import json
    import tempfile

    from lfgraph_plugins.lenslet.grid_cache import cached_estimate

    path = shared_data_root() / "lytro_illum_whiteimage_metadata_imageio" / "lenslet_whiteimage.TXT"
    meta = json.loads(path.read_text())
    truth = grid_from_lytro_metadata(meta)
    t = time.perf_counter()
    img = render_white(truth, (5368, 7728))
    t_render = time.perf_counter() - t
    est = estimate_grid(img)
    m = est.model
    fitted = m.centres().reshape(-1, 2)
    fitted = fitted[(fitted >= 0).all(1) & (fitted <= np.array(img.shape) - 1).all(1)]
    d_fit = cKDTree(truth.centres().reshape(-1, 2)).query(fitted)[0]
    d_det = cKDTree(truth.centres().reshape(-1, 2)).query(est.centres)[0]
    same = (m.n_rows, m.n_cols, m.hex_shift) == (truth.n_rows, truth.n_cols, truth.hex_shift)
    print(
        f"Illum synthetic 5368×7728: pitch err {m.pitch_x - truth.pitch_x:+.5f}/{m.pitch_y - truth.pitch_y:+.5f} px, "
        f"rot err {m.rotation - truth.rotation:+.2e} rad, fitted RMS {np.sqrt(np.mean(d_fit**2)):.4f} px, "
        f"detected {len(est.centres)} RMS {np.sqrt(np.mean(d_det**2)):.4f} px, grid {m.n_rows}×{m.n_cols} "
        f"(same numbering as truth: {same}); render {t_render:.1f} s"
    )
    trees = {"this tree": ROOT} | ({"before": before.resolve()} if before else {})
    res: dict[str, list[dict]] = {k: [] for k in trees}
    with tempfile.TemporaryDirectory(prefix="bench_lenslet_") as tmp:
        white = Path(tmp) / "white.npy"
        np.save(white, img)
        for i in range(runs):  # interleaved, each in a fresh process
            for label, tree in trees.items():
                out = Path(tmp) / f"run{i}.json"
                env = {**os.environ, "LFGRAPH_BENCH_TREE": str(tree)}
                env.pop("PYTHONPATH", None)
                code = f"import bench_lenslet; bench_lenslet._illum_child({str(white)!r}, {str(out)!r})"
                subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=ROOT / "benchmarks")
                res[label].append(json.loads(out.read_text()))
        # the database: a second capture with the same white image pays its sha256 and an .npz load
        cached_estimate(img, cache_dir=Path(tmp))
        t, c = time.perf_counter(), time.process_time()
        _, reused = cached_estimate(img, cache_dir=Path(tmp))
        t_hit, c_hit = time.perf_counter() - t, time.process_time() - c
    med = lambda rs, k: float(np.median([r[k] for r in rs]))  # noqa: E731
    for label, rs in res.items():
        base = med(rs, "base_wall")
        print(f"Illum estimate_grid ({label}, median of {len(rs)} fresh processes): wall {med(rs, 'wall'):.2f} s, "
              f"process CPU {med(rs, 'cpu'):.2f} s; baseline (integer peaks, same processes) wall {base:.2f} s, "
              f"CPU {med(rs, 'base_cpu'):.2f} s; ratio estimate / baseline {med(rs, 'wall') / base:.2f} (wall), "
              f"{med(rs, 'cpu') / med(rs, 'base_cpu'):.2f} (CPU); load average {med(rs, 'load'):.1f}")
    if before:
        a, b = res["this tree"][0]["attrs"], res["before"][0]["attrs"]
        diff = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
        print(f"  this tree / before: wall {med(res['this tree'], 'wall') / med(res['before'], 'wall'):.2f}, "
              f"CPU {med(res['this tree'], 'cpu') / med(res['before'], 'cpu'):.2f}; grid attrs that differ: {diff or 'none'}")
    print(f"  grid database hit (sha256 of the white image + .npz load): wall {t_hit:.2f} s, CPU {c_hit:.2f} s "
          f"(reused: {reused})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--illum", action="store_true", help="also a full-size synthetic Illum white image")
    ap.add_argument("--before", type=Path, help="with --illum: a checkout of another commit (e.g. `git worktree add "
                    "/tmp/before 076a819`) timed interleaved with this tree, in fresh processes")
    ap.add_argument("--illum-only", action="store_true", help="with --illum: skip the F01 part")
    args = ap.parse_args()
    # first, while this process is small: a child's ru_maxrss includes its parent's pages at spawn
    memory = peak_memory_mb(str(F01 / "IMG_2.jpg"))
    if args.illum:
        illum_full(args.runs, args.before)
        if args.illum_only:
            return
    table = scipy.io.loadmat(F01 / "image_cords.mat")["image_cords"].astype(np.float64)
    flat_table = table.reshape(-1, 2) - 1.0
    ty, tx = np.meshgrid(np.arange(table.shape[0]), np.arange(table.shape[1]), indexing="ij")
    print(
        "image  pitch_x  pitch_y  rotation   fitted-vs-table  detected-vs-table  inliers  "
        "baseline-int  table(0,0)->model"
    )
    for n in range(1, 6):
        img = cv2.imread(str(F01 / f"IMG_{n}.jpg"), cv2.IMREAD_GRAYSCALE)
        est = estimate_grid(img)
        m = est.model
        fitted = m.centres().reshape(-1, 2)
        fitted = fitted[(fitted >= 0).all(1) & (fitted <= np.array(img.shape) - 1).all(1)]
        rf, nf = rms_vs(flat_table, fitted)
        rd, nd = rms_vs(flat_table, est.centres)
        ri, _ = rms_vs(flat_table, est.centres[est.inlier])
        rb, nb = rms_vs(flat_table, baseline(img))
        idx = m.nearest_index(flat_table)
        shift = idx - np.column_stack([ty.ravel(), tx.ravel()])
        origin = {tuple(s) for s in np.unique(shift, axis=0).tolist()}
        print(
            f"IMG_{n}  {m.pitch_x:.4f}  {m.pitch_y:.4f}  {m.rotation:+.5f}  {rf:.3f} ({nf}/{len(fitted)})"
            f"  {rd:.3f} ({nd}/{len(est.centres)})  {ri:.3f}  {rb:.3f} ({nb})"
            f"  +{sorted(origin)} of {m.n_rows}×{m.n_cols}"
        )
    img = cv2.imread(str(F01 / "IMG_2.jpg"), cv2.IMREAD_GRAYSCALE)
    t_ours, t_base = [], []
    for _ in range(args.runs):
        t = time.perf_counter()
        estimate_grid(img)
        t_ours.append(time.perf_counter() - t)
        t = time.perf_counter()
        baseline(img)
        t_base.append(time.perf_counter() - t)
    mo, mb = float(np.median(t_ours)), float(np.median(t_base))
    print(
        f"time IMG_2 3280²: estimate_grid median {mo:.2f} s, baseline (integer peaks) {mb:.2f} s, "
        f"ratio {mo / mb:.2f} ({args.runs} runs)"
    )
    print(f"peak memory of estimate_grid on IMG_2 (subprocess ru_maxrss): {memory:.0f} MB")


if __name__ == "__main__":
    main()
