"""Stage ``depth-map``: per-pixel α against ground truth from outside the code (the HCI file,
the synthetic scene's parameters), the stage's output contract and its bad-input messages."""

from __future__ import annotations

import numpy as np
import pytest

from lfgraph.model import FOCAL_STACK_VAR, make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph.testing import shared_data
from lfgraph_plugins.depth.estimate import estimate_alpha_map
from lfgraph_plugins.depth.focus import tenengrad_argmax_depth
from lfgraph_plugins.depth.stage import DepthMap
from lfgraph_plugins.refocus.shift_sum import focal_stack
from lfgraph_plugins.refocus.stage import stack_dataset

CROP = (slice(96, 288), slice(112, 368))  # the head and the wall behind it
ALPHAS = np.round(np.arange(-3.2, 3.45, 0.1), 6)


@pytest.fixture(scope="module")
def antinous_crop():
    from lfgraph_plugins.readers.hci4d import load_hci4d

    ds = load_hci4d(shared_data("hci4d_antinous"))
    lf = ds["lf"].values[:, :, CROP[0], CROP[1]]
    gt = ds["gt_alpha"].values[CROP]  # = −HCI disparity, read from the PFM file
    u, v = ds["u"].values, ds["v"].values
    stack, _ = focal_stack(lf, alphas=ALPHAS, u=u, v=v)
    return lf, stack, gt, u, v


def _badpix(est, gt, border=15):
    err = np.abs(est - gt)[border:-border, border:-border]
    return float((err > 0.07).mean() * 100), float((err**2).mean() * 100)


def test_antinous_crop_badpix_beats_depth_from_focus(antinous_crop):
    lf, stack, gt, u, v = antinous_crop
    alpha, conf = estimate_alpha_map(lf, stack, alphas=ALPHAS, u=u, v=v)
    ours_bad, ours_mse = _badpix(alpha, gt)
    dff_bad, dff_mse = _badpix(tenengrad_argmax_depth(stack, ALPHAS), gt)
    # measured on this crop: ours 8.2 % / MSE×100 15.4 (gradient cost, 16 half sets, 1×1 / 3×3 windows; with
    # 8 half sets 9.4 % / 26.6; the RGB cost 19.9 % / 25.1); plain DFF 43.8 % / 182
    assert ours_bad < 9.5 and ours_mse < 20.0, (ours_bad, ours_mse)
    assert ours_bad < 0.6 * dff_bad and ours_mse < 0.3 * dff_mse, (ours_bad, dff_bad, ours_mse, dff_mse)
    assert conf.shape == gt.shape and 0 <= conf.min() and conf.max() <= 1
    # confidence means something: the confident half of the pixels is far more accurate
    # (measured: median error 0.0093 vs 0.0192, bad share 1.4 % vs 15.0 %)
    err = np.abs(alpha - gt)[15:-15, 15:-15]
    c = conf[15:-15, 15:-15]
    high = c >= np.median(c)
    assert np.median(err[high]) < 0.7 * np.median(err[~high]), (np.median(err[high]), np.median(err[~high]))
    assert (err[high] > 0.07).mean() < 0.3 * (err[~high] > 0.07).mean()


SCENE = {
    "objects": [
        {"name": "near", "alpha": -1.2, "rect": [20, 70, 16, 66]},
        {"name": "far", "alpha": 0.5, "rect": [30, 80, 84, 140]},
    ],
    "background": {"alpha": 1.2, "texture": {"kind": "noise", "scale": 6.0, "contrast": 0.3}},
    "views": (9, 9),
    "size": (100, 160),
    "nearer": "smaller-alpha",
}


def _scene_inputs(alphas=np.round(np.arange(-2.0, 2.05, 0.1), 6)):
    from lfgraph_plugins.synthetic_scene.scene import make_scene

    lf_ds = make_scene(**SCENE)
    lf = lf_ds["lf"].values
    stack, wsum = focal_stack(lf, alphas=alphas, u=lf_ds["u"].values, v=lf_ds["v"].values)
    return lf_ds, stack_dataset(lf_ds, stack, wsum, alphas)


def _ctx(tmp_path):
    return StageContext(capture="scene", node="depth", artifact_dir=tmp_path / "depth.files")


def test_stage_recovers_the_planes_of_a_synthetic_scene(tmp_path):
    lf_ds, stack_ds = _scene_inputs()
    stage = DepthMap()
    out = stage.run({"lf": lf_ds, "stack": stack_ds}, stage.Params(), _ctx(tmp_path))
    assert out["alpha_map"].dims == ("y", "x") and out["confidence"].dims == ("y", "x")
    alpha = out["alpha_map"].values
    # truth from the scene's parameters above, 6 px inside each rectangle (edges move with α)
    for obj in SCENE["objects"]:
        y0, y1, x0, x1 = obj["rect"]
        inner = alpha[y0 + 6 : y1 - 6, x0 + 6 : x1 - 6]
        assert np.abs(np.median(inner) - obj["alpha"]) < 0.02, obj
        assert np.mean(np.abs(inner - obj["alpha"]) < 0.07) > 0.95, obj
    assert np.abs(np.median(alpha[88:95, 10:150]) - 1.2) < 0.02  # background strip
    png = tmp_path / "depth.files" / "alpha_map.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_nan_light_field_names_the_capture(tmp_path):
    lf_ds, stack_ds = _scene_inputs()
    lf_ds["lf"].values[0, 0, 5, 5, 0] = np.nan
    with pytest.raises(ValueError, match=r"capture 'scene'.*light field holds NaN"):
        DepthMap().run({"lf": lf_ds, "stack": stack_ds}, DepthMap.Params(), _ctx(tmp_path))
    assert not (tmp_path / "depth.files" / "alpha_map.png").exists()


def test_mismatched_stack_and_short_grid_are_errors(tmp_path):
    lf_ds, stack_ds = _scene_inputs()
    with pytest.raises(ValueError, match=r"capture 'scene'.*focal stack .* does not match light field"):
        DepthMap().run({"lf": lf_ds, "stack": stack_ds.isel(x=slice(0, 50))}, DepthMap.Params(), _ctx(tmp_path))
    _, short = _scene_inputs(alphas=[0.0, 0.5])
    with pytest.raises(ValueError, match=r"at least 5 α values"):
        DepthMap().run({"lf": lf_ds, "stack": short}, DepthMap.Params(), _ctx(tmp_path))
    lf_empty = lf_ds.isel(y=slice(0, 0))
    with pytest.raises(ValueError, match=r"capture 'scene': empty input"):
        DepthMap().run({"lf": lf_empty, "stack": stack_ds.isel(y=slice(0, 0))}, DepthMap.Params(), _ctx(tmp_path))


def test_distance_map_from_a_depth_calibration(tmp_path):
    import xarray as xr

    lf_ds, stack_ds = _scene_inputs()
    a, b, z0 = 2.0, 150.0, 18.8  # a depth-calibration store's α(z) = a − b/(z − z0), z in mm
    cal = xr.Dataset({"model_params": ("param", [a, b, z0]), "model_cov": (("param", "param2"), np.zeros((3, 3))),
                      "sigma_alpha": ((), 0.01)})
    out = DepthMap().run({"lf": lf_ds, "stack": stack_ds, "depth_calibration": cal}, DepthMap.Params(), _ctx(tmp_path))
    alpha, dist = out["alpha_map"].values, out["distance_mm"].values
    np.testing.assert_allclose(dist, z0 + b / (a - alpha), rtol=1e-5)  # the inverse, written here
    near, far = SCENE["objects"]
    y0, y1, x0, x1 = near["rect"]
    assert abs(np.median(dist[y0 + 6 : y1 - 6, x0 + 6 : x1 - 6]) - (z0 + b / (a - near["alpha"]))) < 1.0  # mm
    assert out.attrs["depth_map"]["distance_model"]["b"] == b
    with pytest.raises(ValueError, match=r"capture 'scene': input 'depth_calibration' is no depth-calibration store"):
        DepthMap().run({"lf": lf_ds, "stack": stack_ds, "depth_calibration": xr.Dataset()}, DepthMap.Params(),
                       _ctx(tmp_path))


@pytest.mark.parametrize("directions", [4, 8, 16])
def test_half_sets_hold_the_views_on_each_side_of_their_line(directions):
    from lfgraph_plugins.depth.cost_volume import half_sets

    u = v = np.arange(-4.0, 5.0)
    group, halves = half_sets(u, v, directions=directions)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    # truth written independently: half h keeps the views at angle within ±90° of 360°·h/directions
    for h in range(directions):
        deg = 360.0 * h / directions
        nx, ny = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        expected = vv * nx + uu * ny >= -1e-9
        members = halves[h][group] > 0
        assert np.array_equal(members, expected), (h, deg)
        # a closed half of the 9×9 views: 36 strictly inside + the 9 on a line at a multiple of 45°;
        # a line at 22.5° + k·45° passes through the centre view only: 40 inside + 1
        assert members.sum() == (45 if deg % 45 == 0 else 41), (h, deg)


def test_five_point_parabola_finds_the_vertex_of_a_sampled_quadratic():
    from lfgraph_plugins.depth.focus import subsample_extremum

    alphas = np.round(np.arange(-1.0, 1.05, 0.1), 6)
    truth = np.array([[-0.437, 0.0], [0.262, 0.883]])  # 0.883: next to the grid end (3-point fit)
    # a quadratic cost: both fits are exact; noise on it: 5 points average it out better
    vol = 4.0 * (alphas[:, None, None] - truth[None]) ** 2 + 1.0
    assert np.abs(subsample_extremum(vol, alphas, minimum=True, points=5) - truth).max() < 1e-5
    rng = np.random.default_rng(0)
    truth_n = rng.uniform(-0.5, 0.5, (64, 64))
    noisy = 4.0 * (alphas[:, None, None] - truth_n[None]) ** 2 + rng.normal(0, 0.004, (alphas.size, 64, 64))
    err3 = np.abs(subsample_extremum(noisy, alphas, minimum=True) - truth_n).mean()
    err5 = np.abs(subsample_extremum(noisy, alphas, minimum=True, points=5) - truth_n).mean()
    assert err5 < 0.8 * err3, (err5, err3)
    with pytest.raises(ValueError, match="points must be 3 or 5"):
        subsample_extremum(vol, alphas, minimum=True, points=4)


def test_view_gradients_of_a_colour_ramp_are_its_luma_slopes():
    from lfgraph_plugins.depth.cost_volume import view_gradients

    yy, xx = np.mgrid[0:12, 0:16].astype(np.float32)
    # R, G, B ramps with their own slopes; Rec. 601 luma slope written here: 0.299·a + 0.587·b + 0.114·c
    img = np.stack([0.02 * xx, 0.01 * xx + 0.03 * yy, -0.04 * yy], axis=-1)
    lf = np.broadcast_to(img, (2, 3) + img.shape).copy()
    g = view_gradients(lf)
    assert g.shape == (2, 3, 12, 16, 2)
    inner = g[:, :, 1:-1, 1:-1]
    np.testing.assert_allclose(inner[..., 0], 0.299 * 0.02 + 0.587 * 0.01, atol=1e-6)  # ∂/∂x
    np.testing.assert_allclose(inner[..., 1], 0.587 * 0.03 - 0.114 * 0.04, atol=1e-6)  # ∂/∂y


def test_unknown_data_cost_is_an_error():
    from lfgraph_plugins.depth.settings import DepthSettings

    lf_ds, stack_ds = _scene_inputs()
    with pytest.raises(ValueError, match=r"data_cost must be one of \('gradient', 'colour'\), got 'census'"):
        estimate_alpha_map(lf_ds["lf"].values, stack_ds[FOCAL_STACK_VAR].values, alphas=stack_ds["alpha"].values,
                           u=lf_ds["u"].values, v=lf_ds["v"].values, settings=DepthSettings(data_cost="census"))


def test_even_layer_window_is_an_error_naming_the_capture(tmp_path):
    lf_ds, stack_ds = _scene_inputs()
    with pytest.raises(ValueError, match=r"capture 'scene'.*layer_window must be a positive odd number and "
                                         r"layer_share in \[0, 1\), got 4, 0.2"):
        DepthMap().run({"lf": lf_ds, "stack": stack_ds}, DepthMap.Params(nearest_tolerance=1.5, layer_window=4),
                       _ctx(tmp_path))
    assert not (tmp_path / "depth.files" / "alpha_map.png").exists()


def test_peak_ratio_confidence_against_hand_computed_curves():
    from lfgraph_plugins.depth.confidence import peak_ratio_confidence

    curves = np.array([
        [5.0, 4.0, 1.0, 2.0, 3.0, 4.0, 2.0, 6.0],  # min 1 at 2; rivals beyond ±2 steps: {2 (at 6), 4, 6} → 1 − 1/2
        [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0],  # flat → 0
        [0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 8.0],  # zero cost at the minimum → 1
        [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 0.5, 0.2],  # min 0.2 at 7; its neighbour 0.5 (1 step) is no rival → 1 − 0.2/4
    ])
    vol = curves.T[:, :, None]  # (alpha, y=4, x=1)
    np.testing.assert_allclose(peak_ratio_confidence(vol, exclude=2)[:, 0], [0.5, 0.0, 1.0, 0.95], atol=1e-6)
    with pytest.raises(ValueError, match="more than 3 α"):
        peak_ratio_confidence(vol[:3], exclude=2)


@pytest.mark.parametrize("directions", [8, 16])
def test_angular_cost_volume_matches_a_direct_formula(directions):
    from scipy.ndimage import map_coordinates

    from lfgraph_plugins.depth.cost_volume import angular_cost_volume, half_sets

    rng = np.random.default_rng(3)
    u = v = np.arange(-2.0, 3.0)
    lf = rng.random((5, 5, 14, 17, 2)).astype(np.float32)
    alphas = np.array([-1.3, 0.0, 0.45, 2.2])
    got = angular_cost_volume(lf, u=u, v=v, alphas=alphas, directions=directions)
    group, halves = half_sets(u, v, directions=directions)
    yy, xx = np.mgrid[0:14, 0:17].astype(float)
    want = np.empty_like(got)
    for ia, a in enumerate(alphas):
        # every view sampled bilinearly at (y + α·u, x + α·v), borders replicated (scipy, order 1)
        samples = np.array([[[map_coordinates(lf[i, j, :, :, c], [yy + a * u[i], xx + a * v[j]], order=1, mode="nearest")
                              for c in range(2)] for j in range(5)] for i in range(5)])  # (u, v, c, y, x)
        per_half = []
        for h in range(directions):
            members = halves[h][group] > 0
            per_half.append(samples[members].var(axis=0).sum(axis=0))  # population variance, summed over channels
        want[ia] = np.min(per_half, axis=0)
    np.testing.assert_allclose(got, want, rtol=2e-4, atol=1e-6)


def test_validation_scene_window_within_its_truth():
    """A window of the ray-traced ``curved`` validation scene (sphere silhouette, an 11-px pole,
    the wall): truth from the scene's geometry, not from any estimator."""
    from lfgraph_plugins.synthetic_scene.raytrace import render_light_field
    from lfgraph_plugins.synthetic_scene.validation import validation_scene

    lf, gt, u, v = render_light_field(validation_scene("curved"), crop=(200, 296, 176, 304))
    alphas = np.round(np.arange(-2.4, 2.45, 0.1), 6)
    stack, _ = focal_stack(lf, alphas=alphas, u=u, v=v)
    alpha, _ = estimate_alpha_map(lf, stack, alphas=alphas, u=u, v=v)
    err = np.abs(alpha - gt)[8:-8, 8:-8]
    dff = np.abs(tenengrad_argmax_depth(stack, alphas) - gt)[8:-8, 8:-8]
    bad, dff_bad = (err > 0.07).mean() * 100, (dff > 0.07).mean() * 100
    # measured: 3.6 % (plain depth from focus 31.9 %); the pole and the silhouette are the errors
    assert bad < 6.0 and bad < 0.3 * dff_bad, (bad, dff_bad)
    assert np.median(err) < 0.03, np.median(err)


def test_input_too_small_for_the_settings_is_an_error(tmp_path):
    lf_ds, stack_ds = _scene_inputs()
    small_lf, small_stack = lf_ds.isel(y=slice(0, 4), x=slice(0, 40)), stack_ds.isel(y=slice(0, 4), x=slice(0, 40))
    with pytest.raises(ValueError, match=r"capture 'scene'.*views of 4×40 px are smaller than the settings' largest "
                                         r"window \(weighted median, 5×5 px"):
        DepthMap().run({"lf": small_lf, "stack": small_stack}, DepthMap.Params(), _ctx(tmp_path))
    DepthMap().run({"lf": small_lf, "stack": small_stack}, DepthMap.Params(median_radius=1), _ctx(tmp_path / "ok"))  # 3×3 fits
    one = lf_ds.isel(u=slice(4, 5), v=slice(3, 5))
    with pytest.raises(ValueError, match=r"capture 'scene'.*at least 3 views for the angular cost, got 1×2"):
        DepthMap().run({"lf": one, "stack": stack_ds}, DepthMap.Params(), _ctx(tmp_path))
    _, four = _scene_inputs(alphas=[-0.3, -0.1, 0.1, 0.3])
    with pytest.raises(ValueError, match=r"capture 'scene'.*at least 5 α values for a depth map, got 4"):
        DepthMap().run({"lf": lf_ds, "stack": four}, DepthMap.Params(), _ctx(tmp_path))
    assert not (tmp_path / "depth.files" / "alpha_map.png").exists()  # nothing written for the failures


def test_nearest_minimum_prefers_the_nearer_of_nearly_equal_minima():
    from lfgraph_plugins.depth.layers import nearest_minimum_index

    # hand-made curves over 9 α (index 0 = nearest): minima at 2 (cost 1.2) and 6 (cost 1.0)
    curve = np.array([3.0, 2.0, 1.2, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0], np.float32)
    cost = np.stack([curve, curve, curve[::-1]], axis=1)[:, :, None]  # (alpha, 3, 1)
    cost[:, 1, 0] = [3.0, 2.0, 1.6, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0]  # the nearer minimum 60 % higher
    assert nearest_minimum_index(cost, tolerance=0.3)[:, 0].tolist() == [2, 6, 2]
    assert nearest_minimum_index(cost, tolerance=0.0)[:, 0].tolist() == [6, 6, 2]  # the global arg-min
    assert nearest_minimum_index(cost, tolerance=0.7)[:, 0].tolist() == [2, 2, 2]
    # a slope (no local minimum) is no rival: a monotone curve keeps its arg-min at the end
    mono = np.linspace(1.0, 2.0, 9, dtype=np.float32)[:, None, None]
    assert nearest_minimum_index(mono, tolerance=5.0)[0, 0] == 0
    with pytest.raises(ValueError, match=r"tolerance must be ≥ 0"):
        nearest_minimum_index(cost, tolerance=-0.1)


def test_layered_minimum_takes_the_nearer_layer_only_where_a_region_shows_it():
    from lfgraph_plugins.depth.layers import layered_minimum_index

    two = np.array([3.0, 2.0, 1.3, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0], np.float32)  # minima at 2 (1.3) and 6 (1.0)
    one = np.array([3.0, 2.8, 2.6, 2.4, 2.2, 2.0, 1.0, 2.0, 3.0], np.float32)  # one minimum, at 6
    cost = np.repeat(one[:, None, None], 12, axis=1).repeat(12, axis=2)  # (alpha, 12, 12)
    cost[:, 0:6, 0:6] = two[:, None, None]  # a 6×6 region of two layers (a reflection)
    cost[:, 9, 9] = two  # and one isolated pixel with the same two minima (noise)
    got = layered_minimum_index(cost, tolerance=0.5, window=5, share=0.2)
    want = np.full((12, 12), 6)
    want[0:6, 0:6] = 2  # the nearer minimum wherever ≥ 20 % of the 5×5 box around shows it too
    np.testing.assert_array_equal(got, want)  # the lone pixel (1 of 25 = 4 %) keeps its arg-min
    # window 1 is the plain rule: the lone pixel switches as well
    assert layered_minimum_index(cost, tolerance=0.5, window=1, share=0.0)[9, 9] == 2
    assert (layered_minimum_index(cost, tolerance=0.2, window=5, share=0.2) == 6).all()  # 1.3 > 1.2 × 1.0
    for kw, msg in (({"window": 4, "share": 0.2}, "window must be a positive odd number, got 4"),
                    ({"window": 5, "share": 1.0}, r"share must be in \[0, 1\), got 1.0")):
        with pytest.raises(ValueError, match=msg):
            layered_minimum_index(cost, tolerance=0.5, **kw)


def _sgm_reference(cost, guide, p1, p2, edge):
    """Four-path semi-global aggregation written out directly (Hirschmüller 2008, eq. 13), the
    jump penalty divided by 1 + |ΔI|/edge and never below p1."""
    na, ny, nx = cost.shape
    total = np.zeros_like(cost, dtype=np.float64)
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        path = np.zeros_like(total)
        ys = range(ny) if dy >= 0 else range(ny - 1, -1, -1)
        xs = list(range(nx)) if dx >= 0 else list(range(nx - 1, -1, -1))
        for y in ys:
            for x in xs:
                py, px = y - dy, x - dx
                if not (0 <= py < ny and 0 <= px < nx):
                    path[:, y, x] = cost[:, y, x]
                    continue
                prev = path[:, py, px]
                q2 = max(p2 / (1 + abs(guide[y, x] - guide[py, px]) / edge), p1)
                for a in range(na):
                    options = [prev[a], prev.min() + q2]
                    options += [prev[a - 1] + p1] if a > 0 else []
                    options += [prev[a + 1] + p1] if a < na - 1 else []
                    path[a, y, x] = cost[a, y, x] + min(options) - prev.min()
        total += path
    return total


def test_semi_global_matches_the_path_recursion_written_out():
    from lfgraph_plugins.depth.aggregate import semi_global

    rng = np.random.default_rng(5)
    cost = rng.random((6, 5, 7)).astype(np.float32)
    guide = rng.random((5, 7)).astype(np.float32)
    got = semi_global(cost, guide=guide, p1=0.2, p2=0.9, edge=0.3)
    np.testing.assert_allclose(got, _sgm_reference(cost, guide, 0.2, 0.9, 0.3), rtol=1e-5)
    with pytest.raises(ValueError, match="guide shape"):
        semi_global(cost, guide=guide.T, p1=0.2, p2=0.9)
