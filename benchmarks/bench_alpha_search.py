"""Benchmark: alpha-search (20-α Tenengrad grid + cubic-spline refinement per ROI) on a full-size capture, new vs old.

    python benchmarks/bench_alpha_search.py [--runs 3] [--data DIR] [--baseline COMMIT]

Input: the 13×13×434×625×3 float32 output of distortion-correction of the full-size synthetic
Illum capture (``node_bench.py``) and its three ROIs (lion, rhino, bear), in memory; the
paper's α grid. Timed interleaved, medians of ``--runs``: the kernel (``search_alpha``) and the
stage (``AlphaSearch.run``: the kernel + the whole image refocused at each refined α), today's
and the baseline commit's, in one process. Printed: wall, process CPU, load average; old / new;
stage / kernel (issue 12 item 4: ≤ 2×); α per ROI, new and old, and the refocused images' PSNR.
"""

from __future__ import annotations

import node_bench as nb


def main() -> None:
    a, sha, ds = nb.node_input(__doc__, "corrected")
    from lfgraph.model import lf_arrays
    from lfgraph.params import AlphaRange, alpha_values
    from lfgraph_plugins.refocus.grid import PAPER_ALPHA
    from lfgraph_plugins.alpha_search.search import search_alpha
    from lfgraph_plugins.alpha_search.stage import AlphaSearch

    old_stage_mod, old_kernel = nb.old("alpha_search.stage"), nb.old("alpha_search.search")
    lf, w, u, v = lf_arrays(ds)
    rois = dict(ds.attrs["rois"])
    grid = alpha_values(AlphaRange(**PAPER_ALPHA))
    ctx = nb.context("search")
    new_stage, old_stage = AlphaSearch(), old_stage_mod.AlphaSearch()
    print(f"alpha-search on {dict(ds['lf'].sizes)} float32, ROIs {rois}")
    new, old = nb.kernel_and_stage(
        sha, a.runs, kernel=lambda: search_alpha(lf, u=u, v=v, rois=rois, alphas=grid, weight=w),
        old_kernel=lambda: old_kernel.search_alpha(lf, u=u, v=v, rois=rois, alphas=grid, weight=w),
        stage=lambda: new_stage.run({"lf": ds}, new_stage.Params(), ctx),
        old_stage=lambda: old_stage.run({"lf": ds}, old_stage.Params(), ctx))
    for i, name in enumerate(new["roi"].values):
        an, ao = float(new["alpha_refined"][i]), float(old["alpha_refined"][i])
        print(f"  {name}: α new {an:+.5f}, old {ao:+.5f}, |Δ| {abs(an - ao):.2e}; grid argmax "
              f"{float(new['alpha_best'][i]):+.2f} / {float(old['alpha_best'][i]):+.2f}; refocused PSNR "
              f"{nb.psnr(new['refocused'].values[i], old['refocused'].values[i]):.1f} dB")


if __name__ == "__main__":
    main()
