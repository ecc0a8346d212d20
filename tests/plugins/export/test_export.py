"""Exports: PNGs of refocused images / stacks and the sharpness-vs-α plot."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph_plugins.export.png import encode, srgb_encode
from lfgraph_plugins.export.stage import ExportPng, PlotSharpness


def ctx(tmp_path, **metadata):
    return StageContext(capture="cap", node="node", metadata=metadata, artifact_dir=tmp_path / "files")


def test_srgb_curve_matches_iec_61966_values():
    np.testing.assert_allclose(srgb_encode(np.array([0.0, 0.002, 0.18, 0.5, 1.0])),
                               [0.0, 0.02584, 0.46135, 0.73536, 1.0], atol=1e-5)
    assert encode(np.array([0.5]), transfer="linear")[0] == 128
    assert encode(np.array([0.5]))[0] == 188
    assert encode(np.array([2.0, -1.0, np.nan]))[0:3].tolist() == [255, 0, 0]
    assert encode(np.array([0.25]), exposure=2.0, transfer="linear", bit_depth=16)[0] == 32768


def test_export_png_writes_one_file_per_roi_in_rgb_order(tmp_path):
    img = np.zeros((2, 6, 8, 3), np.float32)
    img[0, ..., 0] = 0.5  # "lion": red
    img[1, ..., 2] = 1.0  # "brown bear": blue
    ds = xr.Dataset(
        {
            "refocused": (("roi", "y", "x", "channel"), img),
            "focal_stack": (("alpha", "y", "x", "channel"), img),
        },
        coords={"roi": ["lion", "brown bear"], "alpha": [-0.21, 0.0]},
    )
    c = ctx(tmp_path)
    out = ExportPng().run({"images": ds}, ExportPng.Params(), c)
    assert out.attrs["files"] == [
        "refocused_lion.png", "refocused_brown_bear.png", "focal_stack_000_alpha-0.210.png",
        "focal_stack_001_alpha+0.000.png",
    ]
    lion = cv2.imread(str(c.artifact_dir / "refocused_lion.png"), cv2.IMREAD_UNCHANGED)
    assert lion.shape == (6, 8, 3) and lion.dtype == np.uint8
    assert lion[0, 0].tolist() == [0, 0, 188]  # BGR on disk: red = sRGB(0.5)
    bear = cv2.imread(str(c.artifact_dir / "refocused_brown_bear.png"))
    assert bear[0, 0].tolist() == [255, 0, 0]
    assert int(out["file_bytes"].sel(file="refocused_lion.png")) == (c.artifact_dir / "refocused_lion.png").stat().st_size
    json.dumps(out.attrs)
    lin = ExportPng().run({"images": ds}, ExportPng.Params(transfer="linear", variables=["refocused"]), c)
    assert len(lin.attrs["files"]) == 2
    assert cv2.imread(str(c.artifact_dir / "refocused_lion.png"))[0, 0].tolist() == [0, 0, 128]


def test_export_png_mono_image_and_errors(tmp_path):
    ds = xr.Dataset({"image": (("y", "x", "channel"), np.full((5, 7, 1), 0.18, np.float32))})
    c = ctx(tmp_path)
    out = ExportPng().run({"images": ds}, ExportPng.Params(), c)
    grey = cv2.imread(str(c.artifact_dir / "image.png"), cv2.IMREAD_UNCHANGED)
    assert out.attrs["files"] == ["image.png"] and grey.shape == (5, 7) and grey[0, 0] == 118
    with pytest.raises(ValueError, match="nothing to export"):
        ExportPng().run({"images": xr.Dataset({"lf": (("a",), [1.0])})}, ExportPng.Params(), c)
    with pytest.raises(ValueError, match="no variable 'focal_stack' to export"):
        ExportPng().run({"images": ds}, ExportPng.Params(variables=["stack"]), c)


def test_export_png_reads_a_focal_stack_stored_under_its_old_name(tmp_path):
    img = np.full((2, 4, 5, 1), 0.5, np.float32)
    old = xr.Dataset({"stack": (("alpha", "y", "x", "channel"), img)}, coords={"alpha": [0.0, 0.5]})
    c = ctx(tmp_path)
    for variables in (None, ["stack"], ["focal_stack"]):
        out = ExportPng().run({"images": old}, ExportPng.Params(variables=variables), c)
        assert out.attrs["files"] == ["focal_stack_000_alpha+0.000.png", "focal_stack_001_alpha+0.500.png"]


def search_ds():
    alphas = np.round(np.arange(-2, 2.0001, 0.21), 2)
    names = ["lion", "rhino", "brown bear"]
    centres = np.array([-0.8, 0.3, 1.1])
    sharp = np.exp(-((alphas[None] - centres[:, None]) ** 2) / 0.3) * np.array([[1.0], [3.0], [0.5]]) + 0.1
    best = alphas[np.argmax(sharp, axis=1)]
    offsets = np.linspace(-0.2, 0.2, 9)
    fine = np.exp(-((best[:, None] + offsets[None] - centres[:, None]) ** 2) / 0.3) * np.array([[1.0], [3.0], [0.5]]) + 0.1
    return xr.Dataset(
        {
            "sharpness": (("roi", "alpha"), sharp),
            "alpha_best": (("roi",), best),
            "alpha_refined": (("roi",), centres + 0.01),
            "sharpness_fine": (("roi", "refine_offset"), fine),
        },
        coords={"roi": names, "alpha": alphas, "refine_offset": offsets},
        attrs={"metric": "tenengrad (seed paper eq. 12) on the ROI of the refocused image"},
    )


def test_plot_sharpness_writes_png_with_ground_truth(tmp_path):
    meta = {"ground_truth": {"objects": {"lion": {"alpha": -0.8}, "rhino": {"alpha": 0.3, "depth_cm": 25}}}}
    c = ctx(tmp_path, **meta)
    out = PlotSharpness().run({"search": search_ds()}, PlotSharpness.Params(), c)
    png = c.artifact_dir / "sharpness.png"
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 200 and img.shape[1] > 600
    assert out.attrs["files"] == ["sharpness.png"]
    assert out.attrs["ground_truth_alpha"] == {"lion": -0.8, "rhino": 0.3}
    with pytest.raises(ValueError, match="no variable 'sharpness'"):
        PlotSharpness().run({"search": xr.Dataset()}, PlotSharpness.Params(), c)
    bad = search_ds().drop_vars("sharpness_fine").assign(alpha_best=(("alpha",), np.zeros(20)))
    with pytest.raises(ValueError, match=r"'alpha_best' has dims \('alpha',\), expected \('roi',\)"):
        PlotSharpness().run({"search": bad}, PlotSharpness.Params(), c)


def test_plot_sharpness_takes_ground_truth_from_the_search(tmp_path):
    """A synthetic capture carries its truth in the data, not the catalog: the search's
    alpha_truth is drawn (NaN = unknown is left out)."""
    import numpy as np
    import xarray as xr

    from lfgraph.plugins.stage import StageContext
    from lfgraph_plugins.export.stage import PlotSharpness, PlotSharpnessParams

    search = xr.Dataset(
        {"sharpness": (("roi", "alpha"), np.array([[1.0, 3.0, 1.0], [2.0, 1.0, 0.5]])),
         "alpha_truth": (("roi",), [0.05, np.nan])},
        coords={"roi": ["lion", "hedge"], "alpha": [-0.5, 0.0, 0.5]})
    ctx = StageContext(capture="c", node="plot", artifact_dir=tmp_path)
    out = PlotSharpness().run({"search": search}, PlotSharpnessParams(), ctx)
    assert out.attrs["ground_truth_alpha"] == {"lion": 0.05}
    assert (tmp_path / "sharpness.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_sharpness_flat_keywords_still_work_with_a_deprecation_warning(tmp_path):
    from lfgraph_plugins.export.plot import FocusCurves, plot_sharpness

    grid = np.linspace(-1, 1, 5)
    curves = dict(names=["a", "b"], alphas=grid, sharpness=np.vstack([1 - grid**2, 1 - (grid - 0.5) ** 2]),
                  alpha_best=np.array([0.0, 0.5]))
    plot_sharpness(tmp_path / "new.png", FocusCurves(**curves), ground_truth={"a": 0.1})
    with pytest.warns(DeprecationWarning, match="curves=FocusCurves"):
        plot_sharpness(tmp_path / "old.png", ground_truth={"a": 0.1}, **curves)
    new, old = (cv2.imread(str(tmp_path / f)) for f in ("new.png", "old.png"))
    assert new is not None and np.array_equal(new, old)
    with pytest.raises(TypeError, match="unexpected keyword argument.*bogus"):
        plot_sharpness(tmp_path / "bad.png", bogus=1, **curves)
    with pytest.raises(ValueError, match=r"expected \(roi=2, alpha=4\)"):
        plot_sharpness(tmp_path / "bad.png", FocusCurves(names=["a", "b"], alphas=grid[:4], sharpness=curves["sharpness"]))
