"""The napari reader and widget logic without Qt: layers against the synthetic scene's truth
(rendered independently by ``make_scene``) and the focal-stack stage's output."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from napari_scene import ALPHA, SCENE_ARGS
from lfgraph import StageContext
from lfgraph_plugins.napari import reader, widget
from lfgraph_plugins.napari.layers import dataset_layers, focal_stack_layers
from lfgraph_plugins.refocus.stage import FocalStack
from lfgraph_plugins.synthetic_scene.scene import make_scene

ALPHAS = np.round(np.arange(ALPHA["start"], ALPHA["stop"] + 1e-9, ALPHA["step"]), 10)


@pytest.fixture(scope="module")
def truth() -> xr.Dataset:
    return make_scene(seed=SCENE_ARGS["seed"], views=(7, 7), size=tuple(SCENE_ARGS["size"]))


@pytest.fixture(scope="module")
def layers(scene_workdir):
    read = reader.get_reader(str(scene_workdir))
    assert read is not None
    return {kw["name"]: (data, kw, kind) for data, kw, kind in read(str(scene_workdir))}


def _attr(ds, key):
    value = ds.attrs[key]
    return value if isinstance(value, dict) else json.loads(value)


def test_the_light_field_layer_is_the_scene_with_offset_sliders(layers, truth):
    data, kw, kind = layers["scene/source"]
    assert kind == "image" and kw["rgb"] and kw["axis_labels"] == ("u", "v", "y", "x")
    np.testing.assert_array_equal(np.asarray(data), truth["lf"].values)
    # slider world coordinate = view offset: index 0 is offset −3 for 7 views
    assert kw["translate"][:2] == (-3.0, -3.0) and kw["scale"][:2] == (1.0, 1.0)


def test_the_focal_stack_slider_is_alpha(layers, truth):
    data, kw, kind = layers["scene/stack"]
    assert kw["axis_labels"] == ("alpha", "y", "x")
    scale, translate = kw["scale"][0], kw["translate"][0]
    assert translate == pytest.approx(-2.0) and scale == pytest.approx(0.1)
    k = 23  # world α of slider index 23
    assert translate + k * scale == pytest.approx(ALPHAS[k])
    stage = FocalStack()
    out = stage.run({"lf": truth}, stage.Params(alpha=[float(ALPHAS[k])]), StageContext(capture="c", node="n"))
    np.testing.assert_array_equal(np.asarray(data[k]), out["focal_stack"].values[0])


def test_rois_are_rectangles_with_their_names_and_alpha(layers, truth):
    shapes, kw, kind = layers["scene/stack ROIs"]
    assert kind == "shapes" and kw["shape_type"] == "rectangle"
    rois = _attr(truth, "rois")
    objects = _attr(truth, "ground_truth")["objects"]
    assert kw["features"]["name"] == list(rois)
    for (name, (y0, y1, x0, x1)), corners, alpha in zip(rois.items(), shapes, kw["features"]["alpha"]):
        assert corners[:, -2:].min(axis=0).tolist() == [y0, x0] and corners[:, -2:].max(axis=0).tolist() == [y1, x1]
        assert abs(alpha - objects[name]["alpha"]) < 0.05, name


def test_a_non_uniform_alpha_grid_uses_the_index_axis():
    ds = xr.Dataset({"focal_stack": (("alpha", "y", "x", "channel"), np.zeros((3, 2, 2, 1), np.float32))},
                    coords={"alpha": [-1.0, 0.0, 2.0]})
    ((_, kw, _),) = focal_stack_layers(ds, name="s")
    assert kw["scale"][0] == 1.0 and kw["translate"][0] == 0.0 and kw["metadata"]["alpha"] == [-1.0, 0.0, 2.0]


def test_widget_refocus_equals_the_stage_and_the_rectangle_curve_finds_the_object(layers, truth):
    class Layer:  # what napari hands the widget: data + metadata
        data, metadata = layers["scene/source"][0], layers["scene/source"][1]["metadata"]

    stage = FocalStack()
    out = stage.run({"lf": truth}, stage.Params(alpha=[0.37]), StageContext(capture="c", node="n"))
    np.testing.assert_array_equal(widget.refocus_layer(Layer, 0.37), out["focal_stack"].values[0])
    box = _attr(truth, "rois")["obj2"]
    _, values, best = widget.rectangle_curve(Layer, box, ALPHAS)
    assert abs(best - _attr(truth, "ground_truth")["objects"]["obj2"]["alpha"]) < 0.1
    assert int(np.argmax(values)) == int(np.argmin(np.abs(ALPHAS - 0.3)))


# --- bad input ---------------------------------------------------------------------------------
def test_a_folder_lfgraph_did_not_write_is_not_read(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    assert reader.get_reader(str(tmp_path)) is None
    assert reader.get_reader([str(tmp_path), str(tmp_path)]) is None


def test_a_workdir_with_nothing_to_show_is_an_error(tmp_path):
    (tmp_path / reader.WORKDIR_MARKER).write_text("{}")
    with pytest.raises(ValueError, match="no complete store with a light field"):
        reader.get_reader(str(tmp_path))(str(tmp_path))


def test_a_store_of_another_kind_is_named():
    ds = xr.Dataset({"sharpness": (("roi", "alpha"), np.zeros((1, 2)))})
    with pytest.raises(ValueError, match=r"search: no light field, focal stack or α map .*'sharpness'"):
        dataset_layers(ds, name="search")


def test_widget_bad_input(layers):
    class NotLf:
        name, data, metadata = "stack", np.zeros((2, 2, 2)), {"lfgraph": "focal-stack"}

    with pytest.raises(ValueError, match="'stack' is not an lfgraph light field"):
        widget.refocus_layer(NotLf, 0.0)
    with pytest.raises(ValueError, match="draw a rectangle"):
        widget.rectangle_box(None)


def test_sample_data_is_the_synthetic_capture_decoded():
    from lfgraph_plugins.napari.sample import synthetic_capture

    ((data, kw, kind), *_) = synthetic_capture(size=(20, 30))
    assert kind == "image" and kw["axis_labels"] == ("u", "v", "y", "x")
    # the Illum's 15×15 views (lfgraph.model offsets −7 … 7); each view one pixel per lenslet
    assert data.shape[:2] == (15, 15) and kw["translate"][:2] == (-7.0, -7.0)
    # one pixel per lenslet row; columns de-hexed to square pixels (× 2/√3 on the Illum's hex grid)
    assert abs(data.shape[2] - 20) <= 2 and abs(data.shape[3] - 30 * 2 / 3 ** 0.5) <= 2
