"""The calibration chain end to end on synthetic poses, each consumer of the STORED calibration checked
against the synthetic camera's own parameters.

One engine run on a reduced sensor (240 × 320 lenslets, a strongly distorting lens k1 = −1.5, k2 = 2):
the camera's ideal central view of each pose (a 16-bit PNG, the ``image-file`` source) → corners → ``camera-calibration`` (a zarr store) → ``distortion-correction``
(its corners against the same pose rendered without distortion), ``key-parameters`` (z and L_M
against the board's true distance), ``pixel-size-fov`` (FOV against the closed form from the
sensor pitch, the lenslet pitch and f_M; ``yaw_step_deg`` against the overlap two cameras turned
by it really have). Then ``wide-scene`` takes the stored calibration and yaw step and merges three
captures rendered by the camera at those yaws. The truth comes from ``CameraParams`` and the
scene, never from a stage's output; a swapped or mis-scaled coefficient in the store fails a
check here.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.model import STACK_VAR, make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph.store.stores import open_input
from lfgraph_plugins.calibration.corners import find_corners
from lfgraph_plugins.panorama.stage import WideScene
from lfgraph_plugins.synthetic_camera.ideal import ideal_light_field
from lfgraph_plugins.synthetic_camera.optics import HEX_Y, camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, SceneParams
from lfgraph_plugins.synthetic_camera.pinhole import central_pinhole

SIZE = (240, 320)  # lenslets: a 241 × 370 central view
K1, K2 = -1.5, 2.0  # strong: on a 19° × 13° field it still moves the board's corners by pixels
OVERLAP = 0.4  # neighbours share 40 % of the horizontal FOV (enough for the yaw estimate on this crop)
# (distance m, centre m, rotation °, square m); pose 1 fronto-parallel: the pixel-size board
POSES = [(0.40, (0.0, 0.0), (0, 0, 0), 0.0085), (0.22, (0.006, 0.003), (25, 0, 5), 0.0045),
         (0.26, (-0.007, 0.004), (0, 28, -4), 0.0055), (0.30, (0.009, -0.005), (-20, -15, 8), 0.0065),
         (0.35, (-0.010, -0.006), (15, 20, 0), 0.0075), (0.45, (0.015, 0.008), (-28, 5, 3), 0.0095),
         (0.50, (-0.017, 0.009), (10, -28, -6), 0.0105), (0.60, (0.02, -0.011), (20, 20, 10), 0.0125)]
UNDISTORT = "pose-2"


def board(distance, centre, rotation, square):
    return {"name": "board", "distance_m": distance, "centre_m": list(centre), "rotation_deg": list(rotation),
            "texture": {"kind": "checkerboard", "feature_m": square, "contrast": 0.9}}


def base_camera(**kw) -> CameraParams:
    return CameraParams(supersample=1, **kw)


def truth_camera(**kw) -> CameraParams:
    """The synthetic-lytro camera of the catalog below (its sensor sized for SIZE lenslets)."""
    return camera_for_lenslets(*SIZE, base_camera(**kw))


def render_central_view(path, cam: CameraParams, objects: list[dict]) -> None:
    """The camera's ideal central view of a scene, as a 16-bit PNG (an image-file source)."""
    scene = SceneParams.model_validate({"background": {"distance_m": 1.5}, "objects": objects})
    view = ideal_light_field(cam, scene)[0, 0]
    cv2.imwrite(str(path), np.round(np.clip(view[..., ::-1], 0, 1) * 65535).astype(np.uint16))


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    root = tmp_path_factory.mktemp("chain")
    cam = truth_camera(distortion=(K1, K2), noise=False, decode=DecodeGrid(n_views=1))
    sources = {}
    for i, (z, c, r, sq) in enumerate(POSES, start=1):
        render_central_view(root / f"pose-{i}.png", cam, [board(z, c, r, sq)])
        sources[f"pose-{i}"] = {"driver": "image-file", "args": {"path": str(root / f"pose-{i}.png")},
                                "metadata": {"board": {"pattern": [8, 6], "square_mm": sq * 1000}, "fov_board": i == 1}}
    (root / "catalog.yaml").write_text(json.dumps({"captures": sources}))
    pipeline = {
        "catalog": "catalog.yaml", "workdir": "work",
        "groups": {"poses": {"glob": "pose-*", "kind": "checkerboard-poses"}, "one": {"captures": [UNDISTORT]}},
        "stages": {
            "corners": {"plugin": "checkerboard-corners", "inputs": {"lf": "source"}},
            "calibration": {"plugin": "camera-calibration", "group": "poses", "inputs": {"corners": "corners"}},
            "key-parameters": {"plugin": "key-parameters", "group": "poses", "inputs": {"calibration": "calibration"}},
            "fov": {"plugin": "pixel-size-fov", "group": "poses",
                    "inputs": {"corners": "corners", "calibration": "calibration"}, "params": {"overlap": OVERLAP}},
            "undistort": {"plugin": "distortion-correction", "members_of": "one",
                          "inputs": {"lf": "source", "calibration": "calibration"}}}}
    (root / "pipeline.yaml").write_text(json.dumps(pipeline))
    assert main(["run", str(root / "pipeline.yaml"), "--no-progress"]) == 0
    work = root / "work"
    group = work / "_groups" / "poses"
    return {"root": root, "work": work, "calibration": xr.open_zarr(group / "calibration.zarr"),
            "keys": xr.open_zarr(group / "key-parameters.zarr"), "fov": xr.open_zarr(group / "fov.zarr"),
            "undistort": xr.open_zarr(work / UNDISTORT / "undistort.zarr")}


def test_the_stored_calibration_is_the_cameras(chain):
    """Camera matrix and radial distortion in the store against the pinhole the camera's parameters give."""
    truth = central_pinhole(optics(truth_camera(distortion=(K1, K2))))
    cal = chain["calibration"]
    k = cal["camera_matrix"].values
    assert k[0, 0] == pytest.approx(truth.fx, rel=0.01) and k[1, 1] == pytest.approx(truth.fy, rel=0.01)
    assert abs(k[0, 2] - truth.cx) < 2 and abs(k[1, 2] - truth.cy) < 2
    assert list(cal.attrs["image_size"]) == [truth.width, truth.height]
    assert float(cal["rms"]) < 0.1
    # on this crop's 19° × 13° field k1 and k2 trade off, so the radial displacement they give is what is
    # pinned: fx·r·(factor − true factor) over the radii the view holds, against the camera's k1, k2
    k1, k2 = (float(v) for v in cal["distortion"].values)
    r = np.linspace(0, math.hypot(truth.width, truth.height) / 2 / truth.fx, 50)
    moved = truth.fx * r * ((1 + k1 * r**2 + k2 * r**4) - (1 + K1 * r**2 + K2 * r**4))
    print(f"stored k1 {k1:.4f} k2 {k2:.4f}; radial displacement off the truth by ≤ {np.abs(moved).max():.3f} px")
    assert np.abs(moved).max() < 0.5
    assert k1 < 0  # barrel, as the lens


def test_distortion_correction_with_the_stored_calibration_undoes_the_lens(chain):
    """The corrected view's corners against the same pose rendered by the camera without distortion."""
    z, c, r, sq = POSES[int(UNDISTORT.split("-")[1]) - 1]
    render_central_view(chain["root"] / "plain.png", truth_camera(noise=False, decode=DecodeGrid(n_views=1)),
                        [board(z, c, r, sq)])
    grey = cv2.imread(str(chain["root"] / "plain.png"), cv2.IMREAD_UNCHANGED)[..., ::-1] / 65535.0
    want, _ = find_corners(grey, (8, 6))
    bent = cv2.imread(str(chain["root"] / f"{UNDISTORT}.png"), cv2.IMREAD_UNCHANGED)[..., ::-1] / 65535.0
    before, _ = find_corners(bent, (8, 6))
    got, _ = find_corners(chain["undistort"]["lf"].values[0, 0], (8, 6))
    shift = np.linalg.norm(before - want, axis=1)
    err = np.linalg.norm(got - want, axis=1)
    print(f"distortion at the corners ≤ {shift.max():.2f} px; after correction RMS {np.sqrt(np.mean(err ** 2)):.3f}, "
          f"max {err.max():.3f} px")
    assert shift.max() > 1.5  # the lens distortion is real here
    assert np.sqrt(np.mean(err ** 2)) < 0.15 and err.max() < 0.3


def test_key_parameters_use_the_farthest_boards_true_distance(chain):
    keys = chain["keys"]
    truth = central_pinhole(optics(truth_camera(distortion=(K1, K2))))
    far = max(range(len(POSES)), key=lambda i: POSES[i][0])
    assert keys.attrs["pose"] == f"pose-{far + 1}"
    # the board centre's depth from the projection centre (the stop, s = f in front of the lens)
    z_true = (POSES[far][0] - truth.stop_m) * 1000
    assert float(keys["z_mm"]) == pytest.approx(z_true, rel=0.01)
    f = 18.80
    got = float(keys["from_calibration_mm"].sel(parameter="L_M"))
    assert got == pytest.approx(f * z_true / (z_true - f), abs=0.01)


def formula_fov(size_px: tuple[int, int], cam: CameraParams) -> dict[str, float]:
    """Paraxial FOV from the sensor and lens: a decoded pixel is one lenslet row pitch on the sensor, seen
    through f_M (telecentric stop): 2·atan(N · pitch_y / (2 f_M))."""
    pitch = cam.lens_pitch_m * HEX_Y * cam.mla_scale_y
    w, h = size_px[0] * pitch, size_px[1] * pitch
    return {"horizontal": math.degrees(2 * math.atan(w / (2 * cam.focal_length_m))),
            "vertical": math.degrees(2 * math.atan(h / (2 * cam.focal_length_m))),
            "diagonal": math.degrees(2 * math.atan(math.hypot(w, h) / (2 * cam.focal_length_m)))}


def test_fov_matches_the_sensor_and_focal_formula(chain):
    fov = chain["fov"]
    cam = truth_camera(distortion=(K1, K2))
    want = formula_fov(tuple(fov.attrs["frame_size"]), cam)
    got = dict(zip(fov["kind"].values, fov["fov_deg"].values))
    print("FOV", {k: round(float(v), 3) for k, v in got.items()}, "formula", {k: round(v, 3) for k, v in want.items()})
    for kind in ("diagonal", "horizontal", "vertical"):
        assert abs(got[kind] - want[kind]) < 0.1, kind


def test_yaw_step_leaves_the_stated_overlap_between_two_turned_cameras(chain):
    """Two cameras yaw_step apart: where camera 1's left image edge lands in camera 0.

    The wide scene merges distortion-corrected captures, so the cameras here are the camera's
    pinhole without distortion (same fx, principal point, frame)."""
    step = float(chain["fov"]["yaw_step_deg"])
    truth = central_pinhole(optics(truth_camera()))
    left_edge = truth.ray(np.array([-0.5]), np.array([truth.cy]))[0]  # in camera 1's frame
    a = math.radians(step)  # camera 1 turned right by the step: its rays in camera 0's frame
    turned = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]]) @ left_edge
    lens_point = turned @ truth.rotation + np.array([0.0, 0.0, truth.stop_m])  # calibration frame → lens frame
    x = truth.project(lens_point[None, :])[0, 0]
    shared = (truth.width - 0.5 - x) / truth.width
    tol = truth.fx * math.radians(0.1) / truth.width  # 0.1° of yaw as a fraction of the width, at the edge
    print(f"yaw step {step:.3f}°: neighbours share {shared:.4f} of the width (asked {OVERLAP})")
    assert abs(shared - OVERLAP) < tol


def test_wide_scene_merges_captures_turned_by_the_stored_step_with_the_stored_camera(chain):
    """Three captures rendered by the camera at −step, 0, +step (as distortion-correction leaves them): the
    yaws estimated with the stored camera matrix are the rendered ones; stated, the fov store's step."""
    step = float(chain["fov"]["yaw_step_deg"])
    rendered = [-step, 0.0, step]
    wall = {"name": "wall", "distance_m": 1.0, "size_m": [1.6, 0.6],
            "texture": {"kind": "noise", "feature_m": 0.004, "contrast": 0.9}}
    scene = SceneParams.model_validate({"objects": [wall], "background": {"distance_m": 1.5}})
    stacks, views = {}, {}
    for i, yaw in enumerate(rendered):
        cam = truth_camera(noise=False, yaw_deg=yaw, decode=DecodeGrid(n_views=1))
        lf = ideal_light_field(cam, scene).astype(np.float32)
        views[f"cap{i}"] = make_light_field(lf)
        stacks[f"cap{i}"] = xr.Dataset({STACK_VAR: (("alpha", "y", "x", "channel"), lf[0, 0][None])},
                                       coords={"alpha": [0.0], "channel": ["R", "G", "B"]})
    ctx = StageContext(capture="_groups/g", node="wide", group="g", members=("cap0", "cap1", "cap2"),
                       member_metadata={f"cap{i}": {} for i in range(3)})
    group = chain["work"] / "_groups" / "poses"  # the stores as the engine hands them to a stage
    inputs = {"stack": stacks, "views": views, "calibration": open_input(group / "calibration.zarr"),
              "fov": open_input(group / "fov.zarr")}
    out = WideScene().run(inputs, WideScene.Params(min_overlap=0.3), ctx)
    assert out.attrs["yaw_sources"] == ["estimated", "estimated"]
    est = [p["yaw_deg"] for p in out.attrs["yaw_pairs"]]
    print(f"yaw step {step:.3f}°, estimated {[round(e, 4) for e in est]}")
    assert all(abs(e - step) < 0.1 for e in est)
    assert np.allclose(out.attrs["camera_matrix"], chain["calibration"]["camera_matrix"].values)
    stated = WideScene().run(inputs, WideScene.Params(yaw="stated"), ctx)
    np.testing.assert_allclose(stated["yaw_deg"].values, rendered, atol=1e-9)  # the fov store's step
    mid = np.flatnonzero(stated["coverage"].values[stated.sizes["y"] // 2] > 0)
    assert mid.size == mid[-1] - mid[0] + 1  # neighbours sharing 40 % of their view leave no gap between them


def test_vs_truth_judges_each_parameter_by_its_own_target():
    """fx, fy, k1 by the relative error, cx, cy by px; the benchmark's targets by default."""
    from lfgraph_plugins.calibration.vs_truth_stage import VsTruthParams, judge, tolerances

    truth = np.array([1000.0, 1000.0, 300.0, 200.0, -0.34, 0.64])
    tol = tolerances(VsTruthParams())
    ok = judge(truth * np.array([1.0099, 0.9901, 1, 1, 1.099, 3.0]) + np.array([0, 0, 1.99, -1.99, 0, 0]), truth, tol)
    assert ok["met"].tolist() == [True] * 6  # k2 has no target by default
    bad = judge(truth * np.array([1.0101, 1, 1, 1, 0.899, 1]) + np.array([0, 0, 0, 2.01, 0, 0]), truth, tol)
    assert bad["met"].tolist() == [False, True, True, False, False, True]
    assert bad["error"][3] == pytest.approx(2.01) and bad["relative_error"][0] == pytest.approx(0.0101)
