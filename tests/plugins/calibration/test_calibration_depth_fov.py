"""Calibrated distortion correction, pixel size / FOV, depth calibration and key parameters: each against
an independent truth (an undistorted render, the camera's closed-form FOV, the thin-lens α(z), the
paper's own equations), and their bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from lfgraph.model import make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.aberration.stage import DistortionCorrection, DistortionParams
from lfgraph_plugins.calibration.corners import find_corners
from lfgraph_plugins.calibration.depth import DepthCalibrationError, fit_alpha_distance, refocus_intervals
from lfgraph_plugins.calibration.fov import field_of_view, paper_fov_check, yaw_step_deg
from lfgraph_plugins.calibration.keyparams import paper_check
from lfgraph_plugins.synthetic_camera.ideal import ground_truth, ideal_light_field
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, PlaneObject, SceneParams, TextureSpec


def camera(**kw):
    return camera_for_lenslets(200, 280, CameraParams(noise=False, decode=DecodeGrid(n_views=3), **kw))


def board_scene(distance, square, centre=(0.0, 0.0), rotation=(0.0, 0.0, 0.0)):
    return SceneParams(objects=[PlaneObject(name="board", distance_m=distance, centre_m=centre, rotation_deg=rotation,
                                            texture=TextureSpec(kind="checkerboard", feature_m=square, contrast=0.9))])


def calibration_store(cv):
    """A camera-calibration store holding the truth's intrinsics (what a perfect calibration writes)."""
    k = np.array([[cv["fx"], 0, cv["cx"]], [0, cv["fy"], cv["cy"]], [0, 0, 1.0]])
    return xr.Dataset({"camera_matrix": (("row", "col"), k), "distortion": (("coefficient",), [cv["k1"], cv["k2"]])},
                      attrs={"image_size": cv["image_size"]})


def test_a_rendered_distortion_is_undone_by_the_calibrated_coefficients():
    scene = board_scene(0.33, 0.004, (0.014, -0.006), (-12, 18, 4))
    plain = ideal_light_field(camera(), scene)
    cam = camera(distortion=(-1.5, 2.0))
    bent = ideal_light_field(cam, scene)
    truth = ground_truth(cam, scene)["central_view"]
    out = DistortionCorrection().run({"lf": make_light_field(bent), "calibration": calibration_store(truth)},
                                     DistortionParams(), StageContext(capture="c", node="d"))
    want, _ = find_corners(plain[1, 1], (8, 6))
    got, _ = find_corners(out["lf"].values[1, 1], (8, 6))
    before, _ = find_corners(bent[1, 1], (8, 6))
    assert np.linalg.norm(before - want, axis=1).max() > 1.0  # the distortion is real
    err = np.linalg.norm(got - want, axis=1)
    assert np.sqrt(np.mean(err ** 2)) <= 0.1 and err.max() <= 0.25  # resampled + re-detected corners
    assert "calibration (OpenCV k1 -1.5" in out.attrs["distortion"]["source"]


@pytest.mark.parametrize("preset,square", [("9.40mm", 0.02), ("18.80mm", 0.01), ("28.21mm", 0.0065)])
def test_pixel_size_fov_and_board_size_match_the_camera(preset, square):
    cam = camera(focal_preset=preset)
    scene = board_scene(0.40, square)
    truth = ground_truth(cam, scene)
    corners, _ = find_corners(ideal_light_field(cam, scene)[1, 1], (8, 6))
    z = truth["objects"]["board"]["pose"]["centre_mm"][2]  # from the projection centre, as calibration gives it
    w, h = truth["central_view"]["image_size"]
    res = field_of_view(corners, (8, 6), (square * 1000, square * 1000), image_size=(w, h), distance_mm=z)
    fov = truth["central_view"]["fov_deg"]
    assert abs(res.fov_deg["diagonal"] - fov["diagonal"]) < 1.0
    assert abs(res.fov_deg["horizontal"] - fov["horizontal"]) < 1.0
    np.testing.assert_allclose(res.board_size_mm, (9 * square * 1000, 7 * square * 1000), rtol=0.01)
    assert yaw_step_deg(res.fov_deg) == pytest.approx(0.9 * res.fov_deg["horizontal"])
    assert yaw_step_deg(res.fov_deg, rule="paper") == res.fov_deg["diagonal"]


def test_the_papers_fov_numbers_imply_a_horizontal_gap():
    p = paper_fov_check()
    w, h = 0.41 * 625, 0.41 * 434
    z = math.hypot(w, h) / (2 * math.tan(math.radians(36.67 / 2)))
    assert p["z_mm"] == pytest.approx(z) and 465 < z < 475
    assert p["horizontal_deg"] == pytest.approx(math.degrees(2 * math.atan(w / (2 * z))))
    assert 6.0 < p["gap_deg"] < 6.5


def test_depth_model_recovers_the_thin_lens_and_maps_alpha_to_mm():
    opt = optics(CameraParams())
    z = np.arange(200.0, 401.0, 10.0)
    alpha = np.array([np.mean(opt.alpha(v / 1000)) for v in z])
    model = fit_alpha_distance(z, alpha)
    assert model.z0 == pytest.approx(18.8, abs=0.2)  # z from the lens: z0 = f
    unseen = np.array([215.0, 268.0, 344.0, 379.0])
    got = model.distance(np.array([np.mean(opt.alpha(v / 1000)) for v in unseen]))
    np.testing.assert_allclose(got, unseen, atol=0.05)
    noisy = fit_alpha_distance(z, alpha + np.random.default_rng(3).normal(0, 0.01, z.size))
    sd = noisy.distance_std(np.array([np.mean(opt.alpha(0.3))]))[0]
    assert 0.5 < sd < 10  # mm: an α scatter of 0.01 is a few mm at 30 cm
    iv = refocus_intervals(model)
    assert [i["alpha"] for i in iv] == sorted(i["alpha"] for i in iv)  # nearest first, α grows with z
    assert iv[0]["z_from_mm"] == 200.0 and iv[-1]["z_to_mm"] == pytest.approx(400.0)
    widths = [i["z_to_mm"] - i["z_from_mm"] for i in iv]
    assert len(iv) >= 4 and widths[1] < widths[-2]  # nearer whole intervals are narrower (Fig. 11a)


def test_bad_depth_sweeps_are_refused_naming_the_captures():
    with pytest.raises(DepthCalibrationError, match=r"1 distinct distance\(s\) \(sweep-30cm\): fitting .* needs at least 3"):
        fit_alpha_distance(np.array([300.0]), np.array([0.5]), names=["sweep-30cm"])
    with pytest.raises(DepthCalibrationError, match=r"α or distance is NaN for sweep-25cm"):
        fit_alpha_distance(np.array([200.0, 250.0, 300.0]), np.array([-0.7, np.nan, 0.3]),
                           names=["sweep-20cm", "sweep-25cm", "sweep-30cm"])
    with pytest.raises(DepthCalibrationError, match=r"not monotonic in distance: sweep-25cm .* then sweep-30cm"):
        fit_alpha_distance(np.array([200.0, 250.0, 300.0, 350.0]), np.array([-0.7, 0.4, 0.1, 0.6]),
                           names=["sweep-20cm", "sweep-25cm", "sweep-30cm", "sweep-35cm"])


def test_key_parameters_show_where_table2_disagrees_with_eq20():
    rows = {r["parameter"]: r for r in paper_check()}
    assert rows["L_M"]["from_table2_inputs_mm"] == pytest.approx(18.80 * 835.68 / (835.68 - 18.80))
    assert rows["L_M"]["agrees"]
    d_m = 0.20 / 0.047 * (rows["L_M"]["from_table2_inputs_mm"] + 0.047)
    assert rows["D_M"]["from_table2_inputs_mm"] == pytest.approx(d_m) and 81.5 < d_m < 82.5
    assert not rows["D_M"]["agrees"]
    assert rows["D_M"]["with_D_m_0.020_mm"] == pytest.approx(8.20, abs=0.01)
    assert rows["f_m"]["from_table2_inputs_mm"] == pytest.approx(0.40)


def test_real_jeon_board_gives_nearly_one_alpha_over_a_3x3_grid():
    """A (roughly fronto-parallel) plane: one α up to the camera's depth distortion (uncorrected)."""
    from lfgraph.model import view_offsets
    from lfgraph.testing import shared_data
    from lfgraph_plugins.alpha_search.search import search_alpha
    from lfgraph_plugins.readers.images import read_views

    folder = shared_data("calib_lytro_checker_15cm_jeon2015")
    views = read_views([folder / f"view_{r}_{c}.png" for r in range(1, 8) for c in range(1, 8)]).reshape(7, 7, 328, 328, -1)
    rois = {f"r{i}{j}": [y - 40, y + 40, x - 40, x + 40] for i, y in enumerate((60, 164, 268))
            for j, x in enumerate((60, 164, 268))}
    res = search_alpha(views, u=view_offsets(7), v=view_offsets(7), rois=rois,
                       alphas=np.round(np.arange(-2, 2 + 1e-9, 0.21), 10))
    alpha = np.asarray(res.alpha_refined)
    assert np.isfinite(alpha).all() and -0.6 < alpha.mean() < -0.3
    spread = alpha.max() - alpha.min()
    assert 0.005 < spread < 0.1  # one plane, a few hundredths of depth distortion across it


def _search(alpha, *, edge_width):
    """An alpha-search store of one capture: ROIs board and edge (a step of the given width in the refocused image)."""
    grid = np.round(np.arange(-2, 2 + 1e-9, 0.21), 10)
    x = np.arange(40)
    step = np.clip((x - 20) / edge_width + 0.5, 0, 1)
    img = np.broadcast_to(step, (20, 40))[..., None] * np.ones(3)
    return xr.Dataset({"alpha_refined": ("roi", [alpha, alpha]), "alpha_truth": ("roi", [alpha, alpha]),
                       "sharpness": (("roi", "alpha"), np.exp(-((grid[None] - alpha) ** 2)) * np.ones((2, 1))),
                       "refocused": (("roi", "y", "x", "channel"), np.stack([img, img])),
                       "roi_bounds": (("roi", "bound"), [[0, 20, 0, 40], [0, 20, 0, 40]])},
                      coords={"roi": ["board", "edge"], "alpha": grid})


def test_depth_calibration_stage_feeds_distance_mm_to_per_roi_results():
    from lfgraph_plugins.calibration.depth_stage import DepthCalibration, DepthCalibrationParams, distance_of_alpha

    opt = optics(CameraParams())
    z = list(range(200, 401, 20))
    members = {f"sweep-{d}": _search(float(np.mean(opt.alpha(d / 1000))), edge_width=2 + d / 100) for d in z}
    ctx = StageContext(capture="_groups/sweep", node="depth-cal", group="sweep", members=tuple(members),
                       member_metadata={n: {"distance_mm": d} for n, d in zip(members, z)})
    out = DepthCalibration().run({"search": members}, DepthCalibrationParams(edge_roi="edge"), ctx)
    np.testing.assert_allclose(out["distance_from_alpha_mm"].values, z, atol=0.05)
    assert int(out["depth_images"]) == len(out["interval"]) and int(out["paper_depth_images"]) == 6
    widths = out["edge_width_px"].values
    np.testing.assert_allclose(widths, 0.8 * (2 + np.array(z) / 100), rtol=0.05)  # 10–90 % of a linear ramp
    d = distance_of_alpha(out, np.array([float(np.mean(opt.alpha(0.275)))]))
    assert d["distance_mm"][0] == pytest.approx(275.0, abs=0.1)
    assert d["interval_from_mm"][0] <= 275.0 <= d["interval_to_mm"][0]
    one = {"sweep-300": members["sweep-300"]}
    with pytest.raises(Exception, match=r"1 distinct distance\(s\) \(sweep-300\)"):
        DepthCalibration().run({"search": one}, DepthCalibrationParams(),
                               StageContext(capture="_groups/s", node="d", group="s", members=("sweep-300",),
                                            member_metadata={"sweep-300": {"distance_mm": 300}}))


def test_refocus_rois_carries_the_searchs_distance():
    from lfgraph_plugins.refocus.rois import RefocusRois

    lf = make_light_field(np.random.default_rng(1).random((3, 3, 12, 14, 1)))
    search = xr.Dataset({"alpha_refined": ("roi", [0.1]), "distance_mm": ("roi", [312.5]),
                         "distance_std_mm": ("roi", [0.4])}, coords={"roi": ["target"]},
                        attrs={"rois": {"target": [0, 12, 0, 14]}})
    out = RefocusRois().run({"lf": lf, "search": search}, RefocusRois.Params(), StageContext(capture="c", node="r"))
    assert float(out["distance_mm"].sel(roi="target")) == 312.5 and "distance_std_mm" in out
