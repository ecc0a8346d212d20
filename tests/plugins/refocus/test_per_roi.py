"""Stages that work per ROI of an alpha-search result share one reading of it."""

import numpy as np
import pytest
import xarray as xr

from lfgraph.model import make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.baselines.stage import PlanarFilter
from lfgraph_plugins.refocus.rois import RefocusRois
from lfgraph_plugins.refocus.shift_sum import refocus


def _lf():
    return make_light_field(np.random.default_rng(0).random((3, 3, 12, 14, 3)).astype(np.float32))


def test_refocus_rois_refocuses_at_each_searched_alpha():
    lf = _lf()
    search = xr.Dataset({"alpha_refined": ("roi", [-0.4, 0.7])}, coords={"roi": ["a", "b"]},
                        attrs={"rois": {"a": [0, 4, 0, 4], "b": [4, 8, 4, 8]}})
    out = RefocusRois().run({"lf": lf, "search": search}, RefocusRois.Params(), StageContext("c", "ref"))
    assert out.attrs["rois"] == search.attrs["rois"] and list(out["roi"].values) == ["a", "b"]
    for i, a in enumerate((-0.4, 0.7)):
        expected = refocus(lf["lf"].values, alpha=a, u=lf["u"].values, v=lf["v"].values)
        np.testing.assert_allclose(out["refocused"].values[i], expected, atol=1e-6)


@pytest.mark.parametrize("stage, params, pattern", [
    (RefocusRois(), RefocusRois.Params(), r"input 'search' of capture 'c' has no 'alpha_refined'"),
    (PlanarFilter(), PlanarFilter.Params(bw=0.05, from_search=True),
     r"capture 'c': from_search: input 'search' has no 'alpha_refined' \(connect an alpha-search node\)"),
])
def test_a_search_without_alpha_refined_is_refused(stage, params, pattern):
    search = xr.Dataset({"sharpness": (("roi", "alpha"), np.ones((1, 2)))}, coords={"roi": ["a"]})
    with pytest.raises(ValueError, match=pattern):
        stage.run({"lf": _lf(), "search": search}, params, StageContext("c", "n"))
