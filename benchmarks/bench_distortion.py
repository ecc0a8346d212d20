"""Benchmark: distortion-correction (Lanczos-4, one map for every view and its weight), full size, new vs old.

    python benchmarks/bench_distortion.py [--runs 3] [--data DIR] [--baseline COMMIT]

Input: the 13×13×434×625×3 float32 output of vignetting-correction of the full-size synthetic
Illum capture (``node_bench.py``), in memory; ``k1 = −0.02, k2 = 0.004`` (``bench_capture.py``).
Timed interleaved, medians of ``--runs``: the kernel (``undistort_views``) and the stage
(``DistortionCorrection.run``), today's and the baseline commit's, in one process. Printed:
wall, process CPU, load average; old / new; stage / kernel (issue 12 item 4: ≤ 2×); the largest
difference of today's corrected light field from the old one and its PSNR.
"""

from __future__ import annotations

import node_bench as nb


def main() -> None:
    a, sha, ds = nb.node_input(__doc__, "vignetting")
    from lfgraph_plugins.aberration.distortion import RadialDistortion, undistort_views
    from lfgraph_plugins.aberration.stage import DistortionCorrection

    old_stage_mod, old_kernel = nb.old("aberration.stage"), nb.old("aberration.distortion")
    params = nb.NODE_PARAMS["corrected"]
    lf, w = ds["lf"].values, ds["weight"].values
    shape = lf.shape[2:4]
    model = RadialDistortion.for_image(shape, **params)
    old_model = old_kernel.RadialDistortion.for_image(shape, **params)
    ctx = nb.context("corrected")
    new_stage, old_stage = DistortionCorrection(), old_stage_mod.DistortionCorrection()
    print(f"distortion-correction (lanczos) on {dict(ds['lf'].sizes)} float32 ({lf.nbytes / 1e9:.2f} GB)")
    new, old = nb.kernel_and_stage(
        sha, a.runs, kernel=lambda: undistort_views(lf, model, weight=w),
        old_kernel=lambda: old_kernel.undistort_views(lf, old_model, weight=w),
        stage=lambda: new_stage.run({"lf": ds}, new_stage.Params(**params), ctx),
        old_stage=lambda: old_stage.run({"lf": ds}, old_stage.Params(**params), ctx))
    nb.print_differences(new, old, ("lf", "weight", "R_percent"))


if __name__ == "__main__":
    main()
