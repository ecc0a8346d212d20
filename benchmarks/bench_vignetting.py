"""Benchmark: vignetting-correction (border crop, dim-view dehaze + gain) on a full-size capture, new vs old.

    python benchmarks/bench_vignetting.py [--runs 3] [--data DIR] [--baseline COMMIT]

Input: the decoded 15×15×434×625×3 float32 light field of the full-size synthetic Illum capture
(``node_bench.py``: built once with ``lfgraph run``, then reused), in memory; the node's params of
``bench_capture.py`` (``drop_border: 1`` → 13×13 views, ``threshold: 0.97``: the 12 dim corner
views are dehazed). Timed interleaved, medians of ``--runs``: the kernel
(``correct_dim_views`` on the kept views) and the whole stage (``VignettingCorrection.run``:
crop + kernel + dataset), today's and the baseline commit's, in one process. Printed: wall,
process CPU and load average; old / new ratios; stage / kernel (issue 12 item 4: ≤ 2×); the
largest difference of today's output from the old one.
"""

from __future__ import annotations

import numpy as np

import node_bench as nb


def main() -> None:
    a = nb.args(__doc__)
    sha = nb.baseline_package(a.baseline)
    cap = nb.ensure_data(a.data)
    ds = nb.load_store(cap, "decode")
    from lfgraph_plugins.aberration.stage import VignettingCorrection
    from lfgraph_plugins.aberration.vignetting import correct_dim_views

    old_stage_mod, old_kernel = nb.old("aberration.stage"), nb.old("aberration.vignetting")
    params = nb.NODE_PARAMS["vignetting"]
    kept = ds.isel(u=slice(1, -1), v=slice(1, -1))  # drop_border 1, as the stage does
    lf_kept, u, v = kept["lf"].values, kept["u"].values.astype(float), kept["v"].values.astype(float)
    lf_kept_copy = np.ascontiguousarray(lf_kept)  # the old kernel was given a fancy-indexed copy
    ctx = nb.context("vignetting")
    new_stage, old_stage = VignettingCorrection(), old_stage_mod.VignettingCorrection()
    cases = {
        "kernel new": lambda: correct_dim_views(lf_kept, u, v, threshold=params["threshold"]),
        f"kernel old {sha}": lambda: old_kernel.correct_dim_views(lf_kept_copy, u, v, threshold=params["threshold"]),
        "stage new": lambda: new_stage.run({"lf": ds}, new_stage.Params(**params), ctx),
        f"stage old {sha}": lambda: old_stage.run({"lf": ds}, old_stage.Params(**params), ctx),
    }
    print(f"vignetting-correction on {dict(ds['lf'].sizes)} float32 ({ds['lf'].nbytes / 1e9:.2f} GB)")
    t = nb.interleave(cases, a.runs)
    nb.report(t, [(f"kernel old {sha}", "kernel new"), (f"stage old {sha}", "stage new"), ("stage new", "kernel new"),
                  (f"stage old {sha}", f"kernel old {sha}")])
    new, old = t["stage new"]["result"], t[f"stage old {sha}"]["result"]
    print(f"dim views corrected: {int(new['dehazed'].values.sum())} (old {int(old['dehazed'].values.sum())})")
    for k in ("lf", "weight", "gain", "mean_ratio_before", "mean_ratio_after"):
        d = float(np.max(np.abs(new[k].values - old[k].values)))
        extra = f", PSNR {nb.psnr(new[k].values, old[k].values):.1f} dB" if k == "lf" else ""
        print(f"  {k}: max |new − old| {d:.3g}{extra}")


if __name__ == "__main__":
    main()
