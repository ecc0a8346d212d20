"""Stage ``plot-depth-calibration``: Figs. 11–13 from a depth-calibration store built over a sweep whose
α(z) is the thin lens written here, and its refusal of an incomplete store."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.calibration.depth_plots_stage import PlotDepthCalibration
from lfgraph_plugins.calibration.depth_stage import DepthCalibration, DepthCalibrationParams
from lfgraph_plugins.readers.images import srgb_to_linear

F_MM, A, B = 18.8, 1.6, 420.0  # α(z) = A − B / (z − f): the sweep's truth
GRID = np.round(np.arange(-2, 2 + 1e-9, 0.21), 10)


def _member(z_mm: float) -> xr.Dataset:
    """One capture's alpha-search store: a Tenengrad peak at the true α, a step edge that blurs and a text
    patch whose contrast fall with distance."""
    alpha = A - B / (z_mm - F_MM)
    x = np.arange(40)
    edge = np.broadcast_to(np.clip((x - 20) / (2 + z_mm / 100) + 0.5, 0, 1), (20, 40))
    text = 0.5 + (300.0 / z_mm) * (np.random.default_rng(int(z_mm)).random((20, 40)) - 0.5)
    imgs = np.stack([edge, edge, text])[..., None] * np.ones(3)
    return xr.Dataset({"alpha_refined": ("roi", [alpha] * 3), "alpha_truth": ("roi", [alpha] * 3),
                       "sharpness": (("roi", "alpha"), np.exp(-((GRID[None] - alpha) / 0.3) ** 2) * np.ones((3, 1))),
                       "refocused": (("roi", "y", "x", "channel"), imgs),
                       "roi_bounds": (("roi", "bound"), [[0, 20, 0, 40]] * 3)},
                      coords={"roi": ["board", "edge", "label"], "alpha": GRID})


@pytest.fixture(scope="module")
def depth_cal():
    z = list(range(200, 401, 20))
    members = {f"sweep-{d}": _member(float(d)) for d in z}
    ctx = StageContext(capture="_groups/sweep", node="depth-cal", group="sweep", members=tuple(members),
                       member_metadata={n: {"distance_mm": d} for n, d in zip(members, z)})
    out = DepthCalibration().run({"search": members}, DepthCalibrationParams(edge_roi="edge", text_roi="label"), ctx)
    np.testing.assert_allclose(out["model_params"].values, [A, B, F_MM], rtol=1e-3)  # the truth went in
    return out


def _plot(ds, folder):
    ctx = StageContext(capture="_groups/sweep", node="plot-depth-cal", group="sweep", artifact_dir=folder)
    return PlotDepthCalibration().run({"depth_calibration": ds}, PlotDepthCalibration.Params(), ctx)


def test_four_figures_are_written_as_decodable_pngs_that_depend_on_the_data(depth_cal, tmp_path):
    out = _plot(depth_cal, tmp_path / "a")
    names = ["fig11a_alpha_distance", "fig11b_tenengrad_alpha", "fig12_edge_distance", "fig13_text_distance"]
    assert list(out["figure"].values) == names
    images = {}
    for i, name in enumerate(names):
        img = cv2.imread(str(tmp_path / "a" / f"{name}.png"), cv2.IMREAD_COLOR)
        assert img is not None and img.shape == (400, 640, 3)
        rgb = img[..., ::-1]
        ink = (rgb.astype(int).sum(axis=-1) < 600).mean()  # non-white pixels: axes, text, curves
        assert 0.02 < ink < 0.6, (name, ink)
        assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 50  # anti-aliased colour plot, not a blank frame
        # the stored variable is the same picture, linear for the report's sRGB encoding
        np.testing.assert_allclose(out["image"].values[i], srgb_to_linear(rgb / 255.0), atol=1e-6)
        images[name] = rgb
    assert len({im.tobytes() for im in images.values()}) == 4
    # another α(z) (the intervals and the fitted curve move) gives another Fig. 11a, the others unchanged
    moved = depth_cal.copy()
    moved["alpha"] = moved["alpha"] + 0.3
    moved["model_params"] = moved["model_params"] + np.array([0.3, 0.0, 0.0])
    again = _plot(moved, tmp_path / "b")
    diff = np.abs(again["image"].values[0] - out["image"].values[0]).max(axis=-1)
    assert (diff > 0.1).mean() > 0.002
    np.testing.assert_array_equal(again["image"].values[2], out["image"].values[2])


def test_an_incomplete_depth_calibration_store_is_refused_naming_it(depth_cal, tmp_path):
    bad = depth_cal.drop_vars(["edge_width_px", "text_tenengrad"])
    with pytest.raises(ValueError, match=r"_groups/sweep/plot-depth-cal: input depth_calibration is not a complete "
                                         r"depth-calibration store — fig12_edge_distance needs edge_width_px; "
                                         r"fig13_text_distance needs text_tenengrad \(set edge_roi and text_roi"):
        _plot(bad, tmp_path / "c")
    assert not (tmp_path / "c").exists()  # nothing written


def test_the_html_report_shows_the_four_figures_and_the_tables(depth_cal, tmp_path):
    import base64
    import re

    from lfgraph_plugins.report.stage import HtmlReport, ReportParams

    figures = _plot(depth_cal, tmp_path / "plots")
    ctx = StageContext(capture="sweep-30cm", node="report", artifact_dir=tmp_path / "report")
    out = HtmlReport().run({"depth_calibration": depth_cal, "figures": figures}, ReportParams(), ctx)
    html = (tmp_path / "report" / "report.html").read_text(encoding="utf-8")
    shown = re.findall(r"<img src='data:image/png;base64,([^']+)' alt='image figure=(fig1[123][ab]?_\w+)'>", html)
    assert [name for _, name in shown] == list(figures["figure"].values)
    for (data, name), want in zip(shown, figures["image"].values):
        img = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
        small = cv2.resize(np.asarray(want, np.float32), (img.shape[1], img.shape[0]), interpolation=cv2.INTER_AREA)
        assert img.shape[1] == 420  # the report's thumbnail width
        assert np.abs(srgb_to_linear(img / 255.0) - small).mean() < 0.01, name
    assert "interval_from_mm" in html and "edge_width_px" in html  # the calibration's tables beside them
    assert len(out["sections"]) >= 3
