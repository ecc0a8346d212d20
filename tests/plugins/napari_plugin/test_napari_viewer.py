"""A headless napari viewer (Qt offscreen): the lfgraph reader through npe2, the α slider and the
refocus widget, against the focal-stack stage's output."""

from __future__ import annotations

import os

# Qt draws on the Xvfb display pytest-xvfb starts (napari's canvas needs OpenGL: Mesa under Xvfb)

import napari  # noqa: E402  (the test extra installs napari and a Qt binding)
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from npe2 import PluginManager  # noqa: E402

from lfgraph import StageContext  # noqa: E402
from lfgraph_plugins.refocus.stage import FocalStack  # noqa: E402
from lfgraph_plugins.synthetic_scene.scene import make_scene  # noqa: E402
from napari_scene import SCENE_ARGS  # noqa: E402


def _stage_slice(alpha: float) -> np.ndarray:
    truth = make_scene(seed=SCENE_ARGS["seed"], views=(7, 7), size=tuple(SCENE_ARGS["size"]))
    stage = FocalStack()
    return stage.run({"lf": truth}, stage.Params(alpha=[alpha]), StageContext(capture="c", node="n"))["focal_stack"].values[0]


@pytest.fixture
def viewer(qapp):
    v = napari.Viewer(show=False)
    try:
        yield v
    finally:
        v.close()


def test_npe2_finds_the_reader_sample_and_widget(scene_workdir):
    pm = PluginManager.instance()
    pm.discover()
    readers = [r.command for r in pm.iter_compatible_readers([str(scene_workdir)])]
    assert "lfgraph.get_reader" in readers
    contributions = pm.get_manifest("lfgraph").contributions
    assert [s.key for s in contributions.sample_data] == ["synthetic-illum"]
    assert [w.display_name for w in contributions.widgets] == ["Refocus"]


def test_the_alpha_slider_shows_the_stage_slice(viewer, scene_workdir):
    (layer,) = viewer.open(str(scene_workdir / "scene" / "stack.zarr"), plugin="lfgraph")[:1]
    assert viewer.dims.axis_labels[0] == "alpha"
    viewer.dims.set_point(0, 0.3)  # world coordinate = α
    step = viewer.dims.current_step[0]
    assert layer.metadata["alpha"][step] == pytest.approx(0.3)
    np.testing.assert_array_equal(np.asarray(layer._slice.image.raw), _stage_slice(0.3))


def test_the_refocus_widget_equals_the_stage(viewer, scene_workdir):
    viewer.open(str(scene_workdir / "scene" / "source.zarr"), plugin="lfgraph")
    _, widget = viewer.window.add_plugin_dock_widget("lfgraph", "Refocus")
    source, alpha = widget.source, widget.alpha
    assert source.value == "scene/source"
    alpha.value = 0.37
    refocused = viewer.layers["refocused"]
    assert refocused.metadata["alpha"] == pytest.approx(0.37)
    np.testing.assert_array_equal(refocused.data, _stage_slice(0.37))
