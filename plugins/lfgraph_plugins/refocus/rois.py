"""Stage ``refocus-rois``: refocus a light field at the α another search found for each ROI.

The paper's full-reference ground truth (§2.3.2) is the shift-and-average refocus of the
*original* light field at the α of each object; the α come from a search on the processed
light field, so this stage takes both.
"""

from __future__ import annotations

from lfgraph import Stage
from lfgraph.model import IMAGE_DIMS, lf_arrays
from lfgraph_plugins.refocus.per_roi import per_roi_images, refined_alphas


class RefocusRois(Stage):
    id = "refocus-rois"
    version = "1"
    metadata_keys = ()
    description = ("Shift-and-sum refocus of 'lf' at each ROI's alpha_refined from 'search' "
                   "(e.g. the original light field at the corrected one's α: the FR-IQA reference).")
    inputs = ("lf", "search")
    outputs = {"refocused": ("roi",) + IMAGE_DIMS}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.refocus.shift_sum import count_nonfinite, focal_stack  # kernels load when the stage runs

        ds, search = inputs["lf"], inputs["search"]
        alphas = refined_alphas(search, what=f"input 'search' of capture {ctx.capture!r}")
        lf, weight, u, v = lf_arrays(ds)
        bad = count_nonfinite(lf)
        if bad:
            raise ValueError(f"input 'lf' of capture {ctx.capture!r}: {bad} NaN/inf light-field samples")
        images, _ = focal_stack(lf, alphas=alphas, u=u, v=v, weight=weight)
        return per_roi_images(ds, search, images, alphas,
                              attrs={"alpha_source": "alpha_refined of input 'search'"})
