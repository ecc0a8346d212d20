"""Benchmark: decode a full-size Lytro-Illum-like raw (7728×5368, GRBG, 10-bit packed, hexagonal
14.29 px lenslets) into a 15×15×434×625×3 light field.

    python benchmarks/bench_decode.py [--runs 3]

The capture is synthetic and built once: the Illum grid of the real white-image metadata (pitch
20 µm / 1.4 µm, rotation −5.5236e-4 rad, 434 × 541 hexagonal lenslets), a white image of Gaussian
micro-image spots, and a scene (a smooth random texture with per-view disparity) multiplied by
it, mosaicked GRBG, quantised to 10 bits with black level 64 and packed 4 pixels / 5 bytes as in
an ``.LFR``. The capture is written as a real Illum-layout ``.LFR`` container and the white image
into a white-image folder (``.RAW`` + ``.TXT``), in a temporary folder.

Methods, each run in its own subprocess (so ``ru_maxrss`` is that run's peak):

* ``lfgraph``: read (the ``.LFR`` container parsed and sha1-verified, the raw unpacked, the
  white image looked up in its folder and unpacked — the ``lytro-lfr`` reader's path) then
  :func:`lfgraph_plugins.decode.decode_lenslet`, with its per-step times (slicing is fused
  into the resample pass and de-hexing writes the output, so there is no separate "slice" time
  on a hexagonal grid);
* ``baseline``: the same read and radiometry, then the straightforward LFToolbox-shaped path —
  one ``cv2.warpAffine`` of the whole RGB image onto the integer-spaced grid, fancy-index
  slicing of ``17×17`` patches trimmed to ``15×15``, and numpy 1-D interpolation for de-hexing.

Printed: per-step medians, total median, peak RSS, process CPU time and the load average (the
machine may be shared: CPU seconds are the steadier figure), the speed ratio baseline / lfgraph,
and the agreement of the two light fields on the inner views. ``--before DIR`` adds the
``lfgraph`` decode of another checkout, interleaved (ratio this tree / before).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The checkout whose decode is timed (``--before`` runs the ``lfgraph`` method with another one too).
TREE = Path(os.environ.get("LFGRAPH_BENCH_TREE", ROOT))
sys.path[:0] = [str(TREE / "plugins"), str(TREE)]

WIDTH, HEIGHT = 7728, 5368
PITCH = 20e-6 / 1.4e-6
ROTATION = -5.5236e-4
N_ROWS, N_COLS = 434, 541
N_VIEWS = 15
BLACK, WHITE = 64, 1023
DISPARITY = 0.5  # output px per view of the synthetic scene


def illum_grid():
    """The lattice through (7.6, 8.3) counted as LFToolbox counts it (434 × 541 on this sensor)."""
    from lfgraph_plugins.lenslet.grid_model import GridModel, lftoolbox_block

    lattice = GridModel(kind="hex", pitch_x=PITCH, pitch_y=PITCH * math.sqrt(3) / 2, rotation=ROTATION, offset_x=8.3,
                        offset_y=7.6, hex_shift=0.5, n_rows=1, n_cols=1)
    grid = lftoolbox_block(lattice, (HEIGHT, WIDTH))
    assert (grid.n_rows, grid.n_cols) == (N_ROWS, N_COLS), grid
    return grid


def build_capture(folder: Path) -> None:
    """Write capture.LFR and whiteimages/MOD_0000.RAW/.TXT of the synthetic Illum capture."""
    import cv2

    from lfgraph_plugins.decode.demosaic import bayer_masks
    from lfgraph_plugins.decode.resample import view_steps
    from lfgraph_plugins.decode.synthetic import nearest_lenslet
    from lfgraph_plugins.lytro.bitpack import pack_10bit

    grid = illum_grid()
    step_y, step_x = view_steps(grid, n_views=N_VIEWS)
    rng = np.random.default_rng(0)
    tex = np.stack([cv2.resize(rng.random((160, 220)).astype(np.float32), (1100, 800), interpolation=cv2.INTER_CUBIC)
                    for _ in range(3)], -1)
    p_out = grid.pitch_y
    masks = bayer_masks((2, 2), "GRBG")
    site = np.zeros((2, 2), int)
    for k, c in enumerate("RGB"):
        site[masks[c]] = k
    white = np.empty((HEIGHT, WIDTH), np.float32)
    raw = np.empty((HEIGHT, WIDTH), np.float32)
    xs = np.arange(WIDTH, dtype=np.float64)[None, :]
    for y0 in range(0, HEIGHT, 256):
        y1 = min(HEIGHT, y0 + 256)
        ys = np.arange(y0, y1, dtype=np.float64)[:, None]
        r, c, dly, dlx = nearest_lenslet(grid, np.broadcast_to(ys, (y1 - y0, WIDTH)), np.broadcast_to(xs, (y1 - y0, WIDTH)))
        u, v = dly / step_y, dlx / step_x
        spot = np.exp(-(dly**2 + dlx**2) / (2 * (0.33 * PITCH) ** 2))
        spot[(dly**2 + dlx**2 > (0.6 * PITCH) ** 2) | (r < 0) | (r >= N_ROWS) | (c < 0) | (c >= N_COLS)] = 0
        lx = (c + np.where(r % 2 == 1, grid.hex_shift, 0.0)) * grid.pitch_x
        ty = np.clip(r * grid.pitch_y / p_out - DISPARITY * u, 0, 799).astype(np.float32)
        tx = np.clip(lx / p_out - DISPARITY * v, 0, 1099).astype(np.float32)
        val = cv2.remap(tex, tx, ty, cv2.INTER_LINEAR)  # (rows, W, 3)
        ch = site[np.arange(y0, y1)[:, None] % 2, np.arange(WIDTH)[None, :] % 2]
        white[y0:y1] = spot
        raw[y0:y1] = (0.15 + 0.7 * np.take_along_axis(val, ch[..., None], axis=2)[..., 0]) * spot
    from lfgraph_plugins.lytro.container import write_lfr
    from lfgraph_plugins.lytro.illum_metadata import (illum_picture_metadata, illum_private_metadata,
                                                      illum_white_image_metadata)
    from lfgraph_plugins.lytro.illum_models import IllumRawFormat
    from lfgraph_plugins.lytro.white_db import write_white_image

    counts = {name: np.clip(np.round(BLACK + img * 0.9 * (WHITE - BLACK) + rng.normal(0, 1.0, img.shape)), 0, 1023)
              .astype(np.uint16) for name, img in (("white", white), ("raw", raw))}
    # a real Illum-layout LFR container (sha1-verified sections) and a white-image folder
    serial = "B5143909630"
    write_lfr(folder / "capture.LFR", metadata=illum_picture_metadata(raw=IllumRawFormat(width=WIDTH, height=HEIGHT)),
              raw=pack_10bit(counts["raw"]), private_metadata=illum_private_metadata(serial=serial, sensor_serial="0x1"))
    write_white_image(folder / "whiteimages", "MOD_0000", image=counts["white"],
                      metadata=illum_white_image_metadata(raw=IllumRawFormat(width=WIDTH, height=HEIGHT), serial=serial))


def read_capture(folder: Path):
    """The reader's real path: parse + verify the LFR, unpack, look up and unpack the white image."""
    from lfgraph_plugins.lytro.capture import load_lfr

    ds = load_lfr(folder / "capture.LFR", white_images=folder / "whiteimages")
    return ds["raw"].values, ds["white"].values


# ----------------------------------------------------------------------------- baseline


def baseline_decode(raw, white, grid):
    """LFToolbox-shaped decode: whole-image warpAffine to even integer spacing, gather, interp."""
    import cv2

    from lfgraph_plugins.decode.demosaic import demosaic
    from lfgraph_plugins.decode.devignette import devignette, normalise_levels

    t = {}
    t0 = time.perf_counter()
    img = normalise_levels(raw, black_level=BLACK, white_level=WHITE)
    wn = normalise_levels(white, black_level=BLACK, white_level=WHITE)
    img = devignette(img, white=wn, floor=0.05)
    t["devignette"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rgb = demosaic(img, pattern="GRBG")
    del img
    t["demosaic"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    spacing = np.array([16.0, 14.0])  # LFToolbox: ceil to even of (pitch_x, pitch_y)
    scale = spacing / np.array([grid.pitch_x, grid.pitch_y])
    cos, sin = math.cos(grid.rotation), math.sin(grid.rotation)
    # grid frame → scaled integer frame: x' = sx·(R⁻¹(p − o)) + origin'
    rinv = np.array([[cos, sin], [-sin, cos]])
    a = np.diag(scale) @ rinv
    origin = np.array([16.0, 16.0])
    b = origin - a @ np.array([grid.offset_x, grid.offset_y])
    out_w, out_h = int(N_COLS * 16 + 40), int(N_ROWS * 14 + 40)
    warped = cv2.warpAffine(rgb, np.hstack([a, b[:, None]]).astype(np.float64), (out_w, out_h), flags=cv2.INTER_LINEAR)
    del rgb
    t["resample"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    half = N_VIEWS // 2
    off = np.arange(-half, half + 1)
    rows = np.arange(N_ROWS)
    cols = np.arange(N_COLS)
    cy = (origin[1] + rows * 14).astype(int)
    cx = (origin[0] + cols[None, :] * 16 + np.where(rows[:, None] % 2 == 1, 8, 0)).astype(int)
    # isotropic angular sampling would need different steps in y; LFToolbox samples the 14-spaced
    # rows with the same integer offsets and fixes the aspect later ("square s,t"); so do we.
    lf = warped[cy[None, None, :, None] + off[:, None, None, None], cx[None, None] + off[None, :, None, None]]
    del warped
    t["slice"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    x_scale = grid.pitch_x / grid.pitch_y
    n_out = int(math.ceil(N_COLS * x_scale - 1e-6))
    xk = np.arange(n_out) / x_scale
    out = np.empty(lf.shape[:3] + (n_out, 3), np.float32)
    for parity in (0, 1):
        src = np.clip(xk - 0.5 * parity, 0, N_COLS - 1)
        i0 = np.minimum(np.floor(src).astype(int), N_COLS - 2)
        f = (src - i0).astype(np.float32)[:, None]
        sub = lf[:, :, parity::2]
        out[:, :, parity::2] = sub[:, :, :, i0] * (1 - f) + sub[:, :, :, i0 + 1] * f
    t["dehex"] = time.perf_counter() - t0
    return out, t


# ----------------------------------------------------------------------------- runs


def run_one(method: str, folder: Path, result: Path) -> None:
    from lfgraph_plugins.decode import decode_lenslet
    from lfgraph_plugins.decode.models import LensletGeometry, RawLevels

    t0, c0 = time.perf_counter(), time.process_time()
    raw, white = read_capture(folder)
    t_read = time.perf_counter() - t0
    grid = illum_grid()
    t0, c1 = time.perf_counter(), time.process_time()
    if method == "lfgraph":
        lf, weight, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=N_VIEWS), white=white,
                                          levels=RawLevels(bayer="GRBG", black_level=BLACK, white_level=WHITE))
        steps = {k: v for k, v in info["seconds"].items() if k != "total"}
    else:
        lf, steps = baseline_decode(raw, white, grid)
    t_decode = time.perf_counter() - t0
    cpu_decode, cpu_total = time.process_time() - c1, time.process_time() - c0
    c = N_VIEWS // 2
    sample = {f"{u},{v}": lf[u, v, 200:232, 300:332].tolist() for u, v in ((c, c), (c - 4, c + 3))}
    result.write_text(json.dumps({
        "read": t_read, "steps": steps, "decode": t_decode, "total": t_read + t_decode, "shape": list(lf.shape),
        "cpu_decode": cpu_decode, "cpu_total": cpu_total, "load": os.getloadavg()[0],
        "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, "sample": sample,
    }))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--method", choices=("lfgraph", "baseline"), help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--before", type=Path, help="a checkout of another commit: its decode is timed as method "
                    "'before', interleaved (e.g. `git worktree add /tmp/before 076a819`)")
    args = ap.parse_args(argv)
    if args.method:
        run_one(args.method, args.folder, args.result)
        return 0
    with tempfile.TemporaryDirectory(prefix="bench_decode_") as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        build_capture(folder)
        print(f"built the synthetic {WIDTH}×{HEIGHT} capture in {time.perf_counter() - t0:.1f} s "
              f"({(folder / 'capture.LFR').stat().st_size / 1e6:.1f} MB LFR container)")
        results: dict[str, list[dict]] = {"lfgraph": [], "baseline": []} | ({"before": []} if args.before else {})
        for i in range(args.runs):
            for method in results:
                out = folder / f"{method}_{i}.json"
                tree = args.before.resolve() if method == "before" else ROOT
                env = {**os.environ, "LFGRAPH_BENCH_TREE": str(tree)}
                env.pop("PYTHONPATH", None)
                subprocess.run([sys.executable, __file__, "--method", "lfgraph" if method == "before" else method,
                                "--folder", str(folder), "--result", str(out)], check=True, env=env)
                results[method].append(json.loads(out.read_text()))
    med = {m: float(np.median([r["total"] for r in rs])) for m, rs in results.items()}
    for method, rs in results.items():
        print(f"\n{method}: light field {tuple(rs[0]['shape'])}, {len(rs)} runs")
        print(f"  {'read':<12} {np.median([r['read'] for r in rs]):7.2f} s")
        for step in rs[0]["steps"]:
            print(f"  {step:<12} {np.median([r['steps'][step] for r in rs]):7.2f} s")
        runs = ", ".join(f"{r['total']:.2f}" for r in rs)
        print(f"  {'total':<12} {med[method]:7.2f} s   (runs: {runs})")
        print(f"  peak RSS     {max(r['peak_rss_gb'] for r in rs):7.2f} GB")
        print(f"  process CPU  {np.median([r['cpu_total'] for r in rs]):7.2f} s (decode alone "
              f"{np.median([r['cpu_decode'] for r in rs]):.2f} s, wall {np.median([r['decode'] for r in rs]):.2f} s); "
              f"load average {np.median([r['load'] for r in rs]):.1f}")
    print("\n(lfgraph: slicing is fused into 'resample'; 'normalise'+'devignette' = the radiometric correction)")
    print(f"\nspeed ratio baseline / lfgraph: {med['baseline'] / med['lfgraph']:.2f}×")
    if "before" in med:
        cpu = {m: float(np.median([r["cpu_total"] for r in results[m]])) for m in ("lfgraph", "before")}
        same = results["lfgraph"][0]["sample"] == results["before"][0]["sample"]
        print(f"this tree / before: wall {med['lfgraph'] / med['before']:.2f}, CPU {cpu['lfgraph'] / cpu['before']:.2f}; "
              f"sampled patches identical: {same}")
    a, b = results["lfgraph"][0]["sample"], results["baseline"][0]["sample"]
    for key in a:
        diff = np.abs(np.asarray(a[key]) - np.asarray(b[key]))
        print(f"view ({key}) 32×32 patch: lfgraph vs baseline mean |Δ| = {diff.mean():.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
