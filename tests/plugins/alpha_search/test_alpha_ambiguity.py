"""No confident α from no information: flat / ambiguous focus curves give NaN with a reason."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from truth import shifted_copies, smooth_texture

from lfgraph import StageContext
from lfgraph.model import make_light_field, view_offsets
from lfgraph.params import AlphaRange
from lfgraph_plugins.alpha_search.ambiguity import AMBIGUOUS, FLAT, OK, curve_status
from lfgraph_plugins.alpha_search.search import search_alpha
from lfgraph_plugins.alpha_search.stage import AlphaSearch, NoAlphaWarning
from lfgraph_plugins.refocus.rois import RefocusRois

GRID = AlphaRange(start=-2.0, stop=2.0, step=0.21).values()


def _shifted(d, *, n=5, shape=(40, 48), black_cols=None):
    """View (u, v) = a texture displaced by d·(u, v): sharp at α = d (scene parameter)."""
    tex = smooth_texture(shape)
    if black_cols is not None:
        tex[:, black_cols] = 0.0
    return shifted_copies(tex, d, n)


def test_all_black_views_give_no_alpha():
    lf = np.zeros((5, 5, 24, 24, 1), np.float32)
    off = view_offsets(5)
    res = search_alpha(lf, u=off, v=off, rois={"dark": [4, 20, 4, 20]}, alphas=GRID)
    assert np.isnan(res.alpha_best[0]) and np.isnan(res.alpha_refined[0])
    assert res.status == (FLAT,)
    assert res.reason[0] == "sharpness is 0 at every α (at most 0: no texture in the ROI)"


def test_a_single_view_light_field_gives_no_alpha():
    lf = smooth_texture((24, 28))[None, None, :, :, None].astype(np.float32)  # 1 × 1 views: α changes nothing
    res = search_alpha(lf, u=[0.0], v=[0.0], rois={"all": [2, 22, 2, 26]}, alphas=GRID)
    assert np.isnan(res.alpha_refined[0]) and res.status == (FLAT,)
    assert "refocusing does not change the ROI" in res.reason[0]


def test_the_refinement_never_leaves_the_searched_interval():
    lf, off = _shifted(-2.3)  # sharp beyond the grid's first value −2.0
    res = search_alpha(lf, u=off, v=off, rois={"a": [8, 32, 8, 40]}, alphas=GRID)
    assert res.status == (OK,) and res.alpha_best[0] == pytest.approx(-2.0)
    assert -2.0 <= res.alpha_refined[0] <= -2.0 + 0.21
    fine = res.alpha_best[0] + res.refine_offsets
    assert np.all(np.isnan(res.sharpness_fine[0][fine < -2.0 - 1e-9])), "no sample outside the grid"


def test_curve_status_tests():
    alphas = np.linspace(-2, 2, 21)
    peak = 1.0 + np.exp(-((alphas - 0.4) / 0.5) ** 2)
    assert curve_status(alphas, peak) == (OK, "")
    two = 1.0 + np.exp(-((alphas + 1.0) / 0.3) ** 2) + np.exp(-((alphas - 1.0) / 0.3) ** 2)
    status, reason = curve_status(alphas, two)
    assert status == AMBIGUOUS and reason.startswith("2 separate maxima") and "α = -1.000, +1.000" in reason
    noise = 1.0 + 0.05 * np.random.default_rng(1).standard_normal(alphas.size)
    status, reason = curve_status(alphas, noise)
    assert status == AMBIGUOUS and reason.startswith("peak prominence") and "noise σ" in reason
    assert curve_status(alphas, np.full(21, 3.0))[0] == FLAT


def test_stage_keeps_a_textured_roi_and_reports_the_black_one(recwarn):
    lf, off = _shifted(0.6, black_cols=slice(0, 26))
    stage = AlphaSearch()
    rois = {"black": [4, 36, 2, 12], "textured": [6, 34, 32, 46]}
    with pytest.warns(NoAlphaWarning, match=r"capture 'cap', ROI 'black': no α \(flat: sharpness is 0"):
        out = stage.run({"lf": make_light_field(lf)}, stage.Params(alpha=GRID.tolist(), rois=rois),
                        StageContext("cap", "search"))
    assert list(out["status"].values) == ["flat", "ok"]
    assert out["status_reason"].values[0].startswith("sharpness is 0 at every α")
    assert np.isnan(out["alpha_refined"].sel(roi="black")) and np.isnan(out["refocused"].values[0]).all()
    assert abs(float(out["alpha_refined"].sel(roi="textured")) - 0.6) <= 0.03
    lines = stage.summarize(out, StageContext("cap", "search"))
    assert lines[0].startswith("black: no alpha — flat: sharpness is 0")

    # a per-ROI stage downstream says which ROI has no α and why, not a numeric crash
    with pytest.raises(ValueError, match=r"input 'search' of capture 'cap': no α for ROI 'black' "
                                         r"\(flat: sharpness is 0 at every α"):
        RefocusRois().run({"lf": make_light_field(lf), "search": out}, RefocusRois.Params(),
                          StageContext("cap", "ref"))


def test_a_nan_alpha_survives_the_store(tmp_path):
    from lfgraph.store.stores import write_store

    out = xr.Dataset({"alpha_refined": ("roi", [np.nan]), "status": ("roi", np.array(["flat"])),
                      "status_reason": ("roi", np.array(["sharpness is 0 at every α"]))},
                     coords={"roi": ["a"]})
    write_store(out, tmp_path / "s.zarr", provenance={})
    back = xr.open_zarr(tmp_path / "s.zarr")
    assert np.isnan(back["alpha_refined"].values[0]) and str(back["status"].values[0]) == "flat"
