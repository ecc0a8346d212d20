"""Benchmark: the whole VR-scene pipeline (three full-sensor synthetic Illum captures turned −20° / 0° / +20°).

    python benchmarks/bench_vr_scene.py [--workdir DIR]

Runs ``pipelines/vr-scene.yaml`` from scratch (fresh workdir) through the CLI and prints: wall
time; per neighbouring pair the estimated yaw against the catalog's truth (the synthetic
camera's ``yaw_deg``); per capture and object the α found against the ground truth of that
capture (the synthetic camera's α at the object's distance, as the yawed camera sees it); the
wide image's size and gap fraction; per object the merged α map's median over the middle half
of its wide-image ROI against that truth; the machine load (``os.getloadavg``) before and after.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
MEMBERS = ("vr-scene-left", "vr-scene-centre", "vr-scene-right")
TRUE_YAW = {"vr-scene-left": -20.0, "vr-scene-centre": 0.0, "vr-scene-right": 20.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, default=None)
    args = ap.parse_args(argv)
    work = args.workdir or Path(tempfile.mkdtemp(prefix="vr-scene-")) / "work"
    load0 = os.getloadavg()
    t = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "lfgraph", "run", str(ROOT / "pipelines" / "vr-scene.yaml"),
                           "--workdir", str(work), "--no-progress"], capture_output=True, text=True)
    wall = time.perf_counter() - t
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)  # the CLI and its Dask workers, once reaped
    if done.returncode:
        print(done.stdout[-3000:], done.stderr[-3000:], sep="\n")
        return done.returncode
    load1 = os.getloadavg()
    print(f"vr-scene pipeline from scratch: {wall:.1f} s wall, {kids.ru_utime + kids.ru_stime:.1f} s CPU "
          "(3 captures × 8 nodes + group merge + viewer); "
          f"load (1/5/15 min) before {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f}, after {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f}")
    wide = xr.open_zarr(work / "_groups" / "directions" / "wide.zarr")
    for pair, src in zip(wide.attrs["yaw_pairs"], wide.attrs["yaw_sources"]):
        a, b = pair["pair"]
        truth = TRUE_YAW[b] - TRUE_YAW[a]
        print(f"yaw {a} → {b}: {pair['yaw_deg']:+.4f}° ({src}), truth {truth:+.1f}°, error {abs(pair['yaw_deg'] - truth):.4f}°")
    worst = 0.0
    for m in MEMBERS:
        s = xr.open_zarr(work / m / "search.zarr")
        own = m.split("-")[-1]
        for name, found, truth in zip(s["roi"].values, s["alpha_refined"].values, s["alpha_truth"].values):
            tag = "own direction" if str(name).endswith(own) else "neighbour, partly in view"
            print(f"  {m:16s} {str(name):13s} α {found:+.3f}  truth {truth:+.3f}  |Δ| {abs(found - truth):.3f}  ({tag})")
            if str(name).endswith(own):
                worst = max(worst, abs(found - truth))
    amap = wide["alpha_map"].values
    print("merged α map against the truth (median over the middle half of each object's wide-image ROI):")
    for o in wide.attrs["objects"]:
        if o.get("alpha_truth") is None or o["name"] == "backdrop":  # the oblique backdrop has no single α
            continue
        y0, y1, x0, x1 = o["roi"]
        qy, qx = (y1 - y0) // 4, (x1 - x0) // 4
        got = float(np.nanmedian(amap[y0 + qy : y1 - qy, x0 + qx : x1 - qx]))
        print(f"  {o['name']:13s} (from {o['member']}) α map {got:+.3f}  truth {o['alpha_truth']:+.3f}  "
              f"|Δ| {abs(got - o['alpha_truth']):.3f}")
    gap = float((wide["coverage"].values == 0).mean())
    print(f"worst |α − truth| over the nine objects in their own directions: {worst:.3f}")
    print(f"wide image {wide.sizes['x']}×{wide.sizes['y']} px, {wide.sizes['alpha']} depth images, gap {gap:.1%}")
    print(f"viewer: {work / 'vr-scene-centre' / 'viewer.files' / 'index.html'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
