"""Reader ``synthetic-scene``: determinism, the α sign, occlusion, ROIs and ground-truth recovery."""

from __future__ import annotations

import json

import numpy as np
import pydantic
import pytest

from lfgraph.model import view_offsets
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.quality.metrics import tenengrad
from lfgraph_plugins.synthetic_scene.render import coverage
from lfgraph_plugins.synthetic_scene.scene import make_scene
from lfgraph_plugins.synthetic_scene.stage import SyntheticScene
from lfgraph_plugins.synthetic_scene.texture import evaluate, make_texture

from shift_sum_reference import LUMA, shift_sum

CTX = StageContext(capture="synthetic", node="source")
PAD = 16


def padded_grey(ds) -> np.ndarray:
    grey = ds["lf"].values @ LUMA
    return np.pad(grey, ((0, 0), (0, 0), (PAD, PAD), (PAD, PAD)), mode="edge")


def tenengrad_search(grey, u, v, roi) -> float:
    """Best α of a coarse (0.1) then fine (0.01) Tenengrad search over [−2, 2]."""
    coarse = np.arange(-2.0, 2.0001, 0.1)
    best = coarse[np.argmax([tenengrad(shift_sum(grey, u, v, a, roi, pad=PAD)) for a in coarse])]
    fine = best + np.arange(-0.1, 0.1001, 0.01)
    return float(fine[np.argmax([tenengrad(shift_sum(grey, u, v, a, roi, pad=PAD)) for a in fine])])


def flat(name, alpha, rect, color):
    return {"name": name, "alpha": alpha, "rect": rect, "texture": {"kind": "flat"}, "color": color}


@pytest.fixture(scope="module")
def default_scene():
    reader = SyntheticScene()
    return reader.run({}, reader.Params(), CTX)


def test_default_scene_layout_and_attrs(default_scene):
    ds = default_scene
    assert ds["lf"].shape == (13, 13, 160, 240, 3) and ds["lf"].dtype == np.float32
    np.testing.assert_array_equal(ds["u"].values, view_offsets(13))
    assert 0.0 <= float(ds["lf"].min()) and float(ds["lf"].max()) <= 1.0
    gt = ds.attrs["ground_truth"]
    assert {n: o["alpha"] for n, o in gt["objects"].items()} == {"obj1": 1.2, "obj2": 0.3, "obj3": -0.8}
    assert gt["background"]["alpha"] == -1.5 and gt["nearer"] == "larger-alpha"
    assert set(ds.attrs["rois"]) == {"obj1", "obj2", "obj3"}
    json.dumps(ds.attrs)  # JSON-serialisable
    # ROI = rect shrunk by ⌈|α|·6⌉ (13 views: max |u| = 6)
    assert ds.attrs["rois"]["obj1"] == [40 + 8, 140 - 8, 12 + 8, 80 - 8]
    gt_alpha = ds["gt_alpha"].values
    assert gt_alpha[90, 40] == np.float32(1.2) and gt_alpha[5, 5] == np.float32(-1.5)


def test_default_scene_alpha_recovered_by_tenengrad_search(default_scene):
    ds = default_scene
    grey = padded_grey(ds)
    u, v = ds["u"].values, ds["v"].values
    stated = {o.name: o.alpha for o in SyntheticScene.Params().objects}  # the scene's parameters
    assert set(ds.attrs["rois"]) == set(stated)
    for name, roi in ds.attrs["rois"].items():
        truth = stated[name]
        found = tenengrad_search(grey, u, v, roi)
        assert abs(found - truth) <= 0.05, (name, found, truth)


def test_point_moves_by_plus_alpha_times_view_offset():
    """The convention: centre-view point p appears at p + α·(u, v); integer shifts are exact."""
    ds = make_scene(objects=[{"name": "a", "alpha": 1.0, "rect": [10, 50, 10, 60]}],
                    background={"alpha": -2.0}, views=(5, 5), size=(80, 100))
    lf = ds["lf"].values
    centre = lf[2, 2]
    for i, u in enumerate(view_offsets(5)):
        for j, v in enumerate(view_offsets(5)):
            du, dv = int(u), int(v)
            # object interior (α = +1): view(u, v)[p + (u, v)] == centre[p]
            np.testing.assert_allclose(lf[i, j, 20 + du : 40 + du, 20 + dv : 50 + dv], centre[20:40, 20:50], atol=1e-6)
            # background (α = −2): view(u, v)[p − 2·(u, v)] == centre[p], below the object
            np.testing.assert_allclose(lf[i, j, 64 - 2 * du : 68 - 2 * du, 70 - 2 * dv : 80 - 2 * dv],
                                       centre[64:68, 70:80], atol=1e-6)


def test_shift_sum_is_sharp_at_plus_alpha_not_minus():
    ds = make_scene(objects=[{"name": "a", "alpha": 0.8, "rect": [20, 100, 20, 140]}],
                    background={"alpha": -1.5}, views=(9, 9), size=(120, 160))
    grey = padded_grey(ds)
    u, v = ds["u"].values, ds["v"].values
    roi = ds.attrs["rois"]["a"]
    sharp = tenengrad(shift_sum(grey, u, v, 0.8, roi, pad=PAD))
    assert sharp > 3 * tenengrad(shift_sum(grey, u, v, -0.8, roi, pad=PAD))
    assert sharp > tenengrad(shift_sum(grey, u, v, 0.6, roi, pad=PAD))
    assert sharp > tenengrad(shift_sum(grey, u, v, 1.0, roi, pad=PAD))


def test_even_view_count_sub_pixel_placement():
    """10×10 views (half-integer offsets): a flat rect's pixel coverage is its exact box overlap."""
    ds = make_scene(objects=[flat("a", 0.5, [10, 30, 10, 30], [0.9, 0.9, 0.9])],
                    background={"alpha": -1.0, "texture": {"kind": "flat"}, "color": [0.1, 0.1, 0.1]},
                    views=(10, 10), size=(40, 40))
    np.testing.assert_array_equal(ds["u"].values, np.arange(-4.5, 4.51))
    lf = ds["lf"].values[..., 0]
    u = -4.5  # shift −2.25 rows: the rect spans [9.5, 29.5] − 2.25 = [7.25, 27.25]
    col = lf[0, 5, :, 20]  # v = 0.5 → x shift 0.25, column 20 fully inside
    assert np.isclose(col[6], 0.1) and np.isclose(col[7], 0.1 + 0.25 * 0.8) and np.isclose(col[8], 0.9)
    assert np.isclose(col[27], 0.1 + 0.75 * 0.8) and np.isclose(col[28], 0.1)
    np.testing.assert_allclose(coverage(np.array([7.0, 27.0]), 10, 30, 0.5 * u), [0.25, 0.75])


def test_occlusion_order_and_roi_sees_only_its_object():
    objects = [flat("front", 1.0, [10, 50, 10, 50], [0.8, 0.2, 0.2]),
               flat("back", -0.5, [30, 70, 30, 90], [0.2, 0.8, 0.2])]
    background = {"alpha": -1.0, "texture": {"kind": "flat"}, "color": [0.2, 0.2, 0.8]}
    ds = make_scene(objects=objects, background=background, views=(7, 7), size=(80, 100))
    lf = ds["lf"].values
    assert np.allclose(lf[3, 3, 40, 40], [0.8, 0.2, 0.2])  # overlap: the larger α is in front
    assert ds["gt_alpha"].values[40, 40] == np.float32(1.0)
    rois = ds.attrs["rois"]
    for name, color in (("front", [0.8, 0.2, 0.2]), ("back", [0.2, 0.8, 0.2])):
        y0, y1, x0, x1 = rois[name]
        assert np.allclose(lf[:, :, y0:y1, x0:x1], color, atol=1e-6), name  # in every view
        grown = lf[:, :, y0 - 1 : y1 + 1, x0 - 1 : x1 + 1]
        assert not np.allclose(grown, color, atol=1e-6), name  # the ROI is tight
    # "back" ROI avoids the front object's footprint in all views (rect grown by ⌈1.0·3⌉ = 3)
    assert rois["back"][0] >= 53 or rois["back"][2] >= 53
    swapped = make_scene(objects=[dict(o, alpha=-o["alpha"]) for o in objects],
                         background=dict(background, alpha=1.0), nearer="smaller-alpha",
                         views=(7, 7), size=(80, 100))
    assert np.allclose(swapped["lf"].values[3, 3, 40, 40], [0.8, 0.2, 0.2])  # α −1 is now nearer


def test_deterministic_and_seeded():
    params = dict(views=(5, 5), size=(40, 60),
                  objects=[{"name": "a", "alpha": 0.5, "rect": [5, 35, 5, 55]}])
    a, b = make_scene(seed=3, **params), make_scene(seed=3, **params)
    np.testing.assert_array_equal(a["lf"].values, b["lf"].values)
    assert not np.array_equal(a["lf"].values, make_scene(seed=4, **params)["lf"].values)
    noisy = make_scene(seed=3, noise=0.01, **params)["lf"].values
    assert 0.005 < np.std(noisy - a["lf"].values) < 0.015


def test_texture_is_band_limited_and_exact_under_shift():
    rng = np.random.default_rng(0)
    tex = make_texture("noise", scale=6.0, rng=rng)
    assert np.hypot(tex.fy, tex.fx).max() <= 1.4 / 6.0 + 1e-12
    y, x = np.arange(20.0), np.arange(30.0)
    shifted = evaluate(tex, y + 0.37, x - 1.25)
    direct = np.array([[np.sum(tex.amplitude * np.sin(2 * np.pi * (tex.fy * (yy + 0.37) + tex.fx * (xx - 1.25))
                                                      + tex.phase)) for xx in x] for yy in y])
    np.testing.assert_allclose(shifted, direct, atol=1e-12)
    assert np.abs(evaluate(make_texture("checker", scale=8.0, rng=rng), y, x)).max() <= 1.0


def test_reader_params_and_views_pair():
    import warnings

    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # other areas' entry points may not exist yet
        assert load_plugins().registry.reader("synthetic-scene") is SyntheticScene
    reader = SyntheticScene()
    ds = reader.run({}, reader.Params(views=[9, 7], size=[160, 240]), CTX)
    assert ds["lf"].shape == (9, 7, 160, 240, 3)
    assert reader.source_files(reader.Params(), CTX) == []
    with pytest.raises(pydantic.ValidationError, match="extra"):
        reader.Params(sed=1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(background={"alpha": 0.5}), r"object 'obj2' \(α = 0.3\) is behind the background"),
        (dict(objects=[{"name": "a", "alpha": 1, "rect": [0, 10, 0, 10]}] * 2), "'a' is used twice"),
        (dict(objects=[{"name": "a", "alpha": 1, "rect": [20, 10, 0, 10]}]), r"rect \[20, 10, 0, 10\] is empty"),
        (dict(objects=[{"name": "a", "alpha": 3, "rect": [0, 20, 0, 20]}]), "leaves no pixel"),
        (dict(objects=[{"name": "a", "alpha": 1, "rect": [0, 90, 0, 90], "texture": {"scale": 2}}]),
         "too fine for a band-limited noise texture"),
        (dict(objects=[{"name": "a", "alpha": 1, "rect": [0, 90, 0, 90], "color": [0.1, 0.5, 0.5]}]),
         r"± contrast 0.3 leaves \[0, 1\]"),
    ],
)
def test_bad_scenes(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_scene(views=(9, 9), size=(100, 100), **kwargs)
