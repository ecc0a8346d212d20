"""Benchmark of the synthetic Lytro camera: small and full-frame renders, ideal light field.

    python benchmarks/bench_synthetic_camera.py            # small + full frame (≈ 2 min on 2 cores)
    python benchmarks/bench_synthetic_camera.py --quick    # small frame only
    python benchmarks/bench_synthetic_camera.py --ideal    # also the full-frame ideal light field

Prints medians of ≥ 3 runs (wall and process CPU seconds) and, for the full frame, the ratio
to a baseline measured in the same run: the white image alone (geometry + vignetting of every
sub-sample, no scene shading or noise). Peak memory is ``ru_maxrss`` of a subprocess rendering
one full frame. ``write_synthetic_capture`` is the whole ``synthetic-lytro`` source node (render,
LFR + white image files, the 1.1 GB ideal light field and its weight). The machine's load
average is printed: on a shared machine wall time can be several times the CPU time / threads.

Before the compiled kernels (numpy, commit 04c4ba8) the full render took 47 s and the source node
≈ 75 s on a quiet 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

from lfgraph_plugins.synthetic_camera.ideal import ideal_light_field
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.render import render_capture, render_irradiance


def timed(fn, runs: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``runs`` calls."""
    wall, cpu = [], []
    for _ in range(runs):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), statistics.median(cpu)


def peak_rss_mb(code: str) -> float:
    """``ru_maxrss`` (MB) of a subprocess running ``code``."""
    prog = f"import resource\n{code}\nprint(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    out = subprocess.run([sys.executable, "-c", prog], check=True, capture_output=True, text=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small frame only")
    ap.add_argument("--ideal", action="store_true", help="also time the full-frame ideal light field")
    args = ap.parse_args()
    scene = SceneParams()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")

    small = camera_for_lenslets(40, 60)
    w, c = timed(lambda: render_capture(small, scene), 5)
    print(f"small 40×60 lenslets ({small.width}×{small.height} px) render_capture: {w:.2f} s wall, {c:.2f} s CPU")
    w, c = timed(lambda: ideal_light_field(small, scene), 5)
    print(f"small ideal_light_field 15×15×41×70×3: {w:.2f} s wall, {c:.2f} s CPU")
    if args.quick:
        return

    full = CameraParams()
    base_w, base_c = timed(lambda: render_irradiance(full, None), 3)
    print(f"full 7728×5368 baseline (white image only): {base_w:.1f} s wall, {base_c:.1f} s CPU")
    w, c = timed(lambda: render_capture(full, scene), 3)
    print(f"full 7728×5368 render_capture (2×2 supersampling, {full.threads} threads, noise): {w:.1f} s wall, "
          f"{c:.1f} s CPU — {w / base_w:.2f}× the baseline")
    import tempfile

    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture

    with tempfile.TemporaryDirectory() as tmp:
        w, c = timed(lambda: write_synthetic_capture(tmp, full, scene, seed=0), 3)
    print(f"full source node write_synthetic_capture (render + LFR + white + ideal LF 1.1 GB): {w:.1f} s wall, "
          f"{c:.1f} s CPU")
    rss = peak_rss_mb("from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams\n"
                      "from lfgraph_plugins.synthetic_camera.render import render_capture\n"
                      "render_capture(CameraParams(), SceneParams())")
    print(f"full-frame render peak RSS: {rss:.0f} MB")
    if args.ideal:
        w, c = timed(lambda: ideal_light_field(full, scene), 1)
        print(f"full ideal_light_field 15×15×434×625×3 (1.1 GB): {w:.1f} s wall, {c:.1f} s CPU (1 run)")


if __name__ == "__main__":
    main()
