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

import numpy as np

import node_bench as nb


def main() -> None:
    a = nb.args(__doc__)
    sha = nb.baseline_package(a.baseline)
    cap = nb.ensure_data(a.data)
    ds = nb.load_store(cap, "vignetting")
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
    cases = {
        "kernel new": lambda: undistort_views(lf, model, weight=w),
        f"kernel old {sha}": lambda: old_kernel.undistort_views(lf, old_model, weight=w),
        "stage new": lambda: new_stage.run({"lf": ds}, new_stage.Params(**params), ctx),
        f"stage old {sha}": lambda: old_stage.run({"lf": ds}, old_stage.Params(**params), ctx),
    }
    print(f"distortion-correction (lanczos) on {dict(ds['lf'].sizes)} float32 ({lf.nbytes / 1e9:.2f} GB)")
    t = nb.interleave(cases, a.runs)
    nb.report(t, [(f"kernel old {sha}", "kernel new"), (f"stage old {sha}", "stage new"), ("stage new", "kernel new"),
                  (f"stage old {sha}", f"kernel old {sha}")])
    new, old = t["stage new"]["result"], t[f"stage old {sha}"]["result"]
    for k in ("lf", "weight", "R_percent"):
        d = float(np.max(np.abs(new[k].values - old[k].values)))
        extra = f", PSNR {nb.psnr(new[k].values, old[k].values):.1f} dB" if k == "lf" else ""
        print(f"  {k}: max |new − old| {d:.3g}{extra}")


if __name__ == "__main__":
    main()
