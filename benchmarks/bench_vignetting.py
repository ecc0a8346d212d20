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
    a, sha, ds = nb.node_input(__doc__, "decode")
    from lfgraph_plugins.aberration.stage import VignettingCorrection
    from lfgraph_plugins.aberration.vignetting import correct_dim_views

    old_stage_mod, old_kernel = nb.old("aberration.stage"), nb.old("aberration.vignetting")
    params = nb.NODE_PARAMS["vignetting"]
    kept = ds.isel(u=slice(1, -1), v=slice(1, -1))  # drop_border 1, as the stage does
    lf_kept, u, v = kept["lf"].values, kept["u"].values.astype(float), kept["v"].values.astype(float)
    lf_kept_copy = np.ascontiguousarray(lf_kept)  # the old kernel was given a fancy-indexed copy
    ctx = nb.context("vignetting")
    new_stage, old_stage = VignettingCorrection(), old_stage_mod.VignettingCorrection()
    print(f"vignetting-correction on {dict(ds['lf'].sizes)} float32 ({ds['lf'].nbytes / 1e9:.2f} GB)")
    new, old = nb.kernel_and_stage(
        sha, a.runs, kernel=lambda: correct_dim_views(lf_kept, u, v, threshold=params["threshold"]),
        old_kernel=lambda: old_kernel.correct_dim_views(lf_kept_copy, u, v, threshold=params["threshold"]),
        stage=lambda: new_stage.run({"lf": ds}, new_stage.Params(**params), ctx),
        old_stage=lambda: old_stage.run({"lf": ds}, old_stage.Params(**params), ctx))
    print(f"dim views corrected: {int(new['dehazed'].values.sum())} (old {int(old['dehazed'].values.sum())})")
    nb.print_differences(new, old, ("lf", "weight", "gain", "mean_ratio_before", "mean_ratio_after"))


if __name__ == "__main__":
    main()
