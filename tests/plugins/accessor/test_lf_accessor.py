"""``ds.lf``: against the synthetic scene's truth (each object's α), the focal-stack stage's own
output, the conventions of :mod:`lfgraph.model` and bad input."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest
import xarray as xr

import lfgraph_plugins.accessor.lightfield as lightfield
from lfgraph import StageContext
from lfgraph.model import make_light_field
from lfgraph_plugins.refocus.stage import FocalStack
from lfgraph_plugins.synthetic_scene.scene import make_scene

ALPHAS = np.round(np.arange(-2.0, 2.0001, 0.1), 10)


@pytest.fixture(scope="module")
def scene() -> xr.Dataset:
    """The default three-object scene (α 1.2, 0.3, −0.8 before a background at −1.5), 7×7 views."""
    return make_scene(views=(7, 7), size=(160, 240), seed=3)


@pytest.fixture(scope="module")
def stack(scene) -> xr.Dataset:
    return scene.lf.focal_stack(ALPHAS)


def test_refocus_equals_the_focal_stack_stage(scene):
    stage = FocalStack()
    out = stage.run({"lf": scene}, stage.Params(alpha=[0.3, -0.8]), StageContext(capture="c", node="n"))
    for k, alpha in enumerate((0.3, -0.8)):
        np.testing.assert_array_equal(scene.lf.refocus(alpha).values, out["focal_stack"].values[k])
    assert scene.lf.refocus(0.3)["alpha"].item() == 0.3


def test_refocus_at_zero_is_the_mean_of_the_views(scene):
    # an independent formula: α = 0 shifts nothing, so the refocused image is the plain view mean
    expected = scene["lf"].values.astype(np.float64).mean(axis=(0, 1))
    np.testing.assert_allclose(scene.lf.refocus(0.0).values, expected, atol=2e-6)


def _attr(ds, key):
    value = ds.attrs[key]
    return value if isinstance(value, dict) else json.loads(value)


def test_best_alpha_of_each_object_matches_the_scene(scene):
    for name, obj in _attr(scene, "ground_truth")["objects"].items():
        assert abs(scene.lf.best_alpha(name) - obj["alpha"]) < 0.02, name


def test_best_alpha_of_a_stack_is_the_vertex_through_its_sharpest_slices(scene, stack):
    # independent formula: the least-squares parabola through the 3 samples around the maximum
    curve = stack.lf.sharpness("obj2").values
    k = int(np.argmax(curve))
    c2, c1, _ = np.polyfit(ALPHAS[k - 1:k + 2] - ALPHAS[k], curve[k - 1:k + 2], 2)
    assert stack.lf.best_alpha("obj2") == pytest.approx(ALPHAS[k] - c1 / (2 * c2), abs=1e-9)
    # the object's α, within the grid step (bilinear stacks pixel-lock towards integer shifts)
    for name, obj in _attr(scene, "ground_truth")["objects"].items():
        assert abs(stack.lf.best_alpha(name) - obj["alpha"]) < 0.2, name


def test_sharpness_peaks_at_the_object_and_is_tenengrad_of_the_crop(scene, stack):
    from lfgraph_plugins.quality.metrics import tenengrad

    curve = stack.lf.sharpness("obj2")
    assert curve.dims == ("alpha",)
    assert abs(float(curve["alpha"][int(np.argmax(curve.values))]) - 0.3) < 0.051
    y0, y1, x0, x1 = _attr(scene, "rois")["obj2"]
    k = int(np.argmin(np.abs(ALPHAS - 1.0)))
    assert curve.values[k] == pytest.approx(tenengrad(stack["focal_stack"].values[k, y0:y1, x0:x1]))


def test_lazy_on_dask_and_identical_once_computed(scene):
    chunked = scene.chunk({"u": 1})
    lazy = chunked.lf.focal_stack([0.3, 1.2])
    assert lazy["focal_stack"].chunks is not None  # nothing computed yet
    eager = scene.lf.focal_stack([0.3, 1.2])
    np.testing.assert_array_equal(lazy["focal_stack"].values, eager["focal_stack"].values)
    np.testing.assert_array_equal(lazy["weight_sum"].values, eager["weight_sum"].values)


@pytest.mark.parametrize("n, centre", [(7, 0.0), (6, -0.5)])
def test_central_view_follows_the_model_rule(n, centre):
    rng = np.random.default_rng(n)
    ds = make_light_field(rng.random((n, n, 4, 5, 3), dtype=np.float32))
    view = ds.lf.central_view()
    assert float(view["u"]) == centre and float(view["v"]) == centre
    i = (n - 1) // 2  # lfgraph.model: (n − 1) // 2
    np.testing.assert_array_equal(view.values, ds["lf"].values[i, i])
    np.testing.assert_array_equal(ds.lf.view(centre + 1, centre).values, ds["lf"].values[i + 1, i])


def test_plot_draws_a_contact_sheet_and_a_curve(scene, stack):
    sheet = scene.lf.plot(max_views=3)
    assert len(sheet.axes) == 9
    curve = stack.lf.plot("obj1")
    (ax,) = curve.axes
    assert len(ax.lines) == 2
    best = float(ax.get_legend().get_texts()[0].get_text().split("=")[1])
    assert best == pytest.approx(stack.lf.best_alpha("obj1"), abs=1e-3)


def test_doctests():
    failed, tried = doctest.testmod(lightfield, raise_on_error=False)
    assert tried > 0 and failed == 0


# --- bad input ---------------------------------------------------------------------------------
def test_a_dataset_missing_u_names_the_dim(scene):
    broken = scene.rename({"u": "row_of_views"})
    with pytest.raises(ValueError, match=r"missing 'u'"):
        broken.lf.refocus(0.0)


def test_a_store_of_another_kind_is_named(stack):
    with pytest.raises(ValueError, match=r"needs a 'lf' variable .* has \['focal_stack', 'weight_sum'\]"):
        stack.lf.central_view()


def test_an_alpha_outside_the_stack_is_refused(stack):
    with pytest.raises(ValueError, match=r"α = 2.5 is not in the stack \(41 α from -2 to 2\)"):
        stack.lf.at(2.5)
    np.testing.assert_array_equal(stack.lf.at(0.3).values, stack["focal_stack"].sel(alpha=0.3).values)


def test_a_peak_at_the_stack_end_is_not_an_answer(scene):
    narrow = scene.lf.focal_stack([0.5, 0.7, 0.9])  # obj1 is at 1.2: sharpest at the last slice
    with pytest.raises(ValueError, match=r"sharpest at the grid's end \(α = 0.9"):
        narrow.lf.best_alpha("obj1")


def test_bad_rois(stack):
    with pytest.raises(ValueError, match=r"no ROI named 'obj9'.*obj1"):
        stack.lf.sharpness("obj9")
    with pytest.raises(ValueError, match=r"outside the 160×240 image"):
        stack.lf.sharpness([0, 10, 230, 250])
    with pytest.raises(ValueError, match=r"no view at u = 9"):
        make_light_field(np.zeros((3, 3, 2, 2, 1), np.float32)).lf.view(9, 0)


def test_non_finite_alphas_are_refused(scene):
    with pytest.raises(ValueError, match="finite"):
        scene.lf.focal_stack([0.0, float("nan")])


def test_best_alpha_of_a_flat_roi_is_refused():
    flat = make_light_field(np.full((5, 5, 40, 40, 1), 0.5, np.float32))
    with pytest.raises(ValueError, match="flat"):
        flat.lf.best_alpha([5, 30, 5, 30])
