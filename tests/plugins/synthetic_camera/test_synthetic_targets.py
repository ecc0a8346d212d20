"""Synthetic calibration targets: posed checkerboards, lens distortion, camera yaw, f_M presets and the
closed-form truth — each against an independent computation written here (OpenCV's projectPoints of
the stated K, k1, k2 and pose; rotation matrices spelled out; the FOV from K)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from lfgraph_plugins.calibration.corners import board_points, find_corners
from lfgraph_plugins.synthetic_camera.ideal import ground_truth, ideal_light_field
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, PlaneObject, SceneParams, TextureSpec

SQUARE = 0.004  # 4 mm squares: a 9 × 7 board of 42 × 34 mm with its margin, in a 201 × 324 px crop


def camera(**kw) -> CameraParams:
    return camera_for_lenslets(200, 280, CameraParams(noise=False, decode=DecodeGrid(n_views=3), **kw))


def board(distance=0.35, centre=(0.0, 0.0), rotation=(0.0, 0.0, 0.0)) -> PlaneObject:
    return PlaneObject(name="board", distance_m=distance, centre_m=centre, rotation_deg=rotation,
                       texture=TextureSpec(kind="checkerboard", feature_m=SQUARE, contrast=0.9))


def central(cam, scene):
    lf = ideal_light_field(cam, scene)
    n = lf.shape[0]
    return lf[n // 2, n // 2]


def opencv_projection(truth, *, with_distortion=True):
    """The truth's board corners through cv2.projectPoints with the truth's K and k1, k2."""
    cv = truth["central_view"]
    b = truth["objects"]["board"]["pose"]["board"]
    k = np.array([[cv["fx"], 0, cv["cx"]], [0, cv["fy"], cv["cy"]], [0, 0, 1.0]])
    dist = np.array([cv["k1"], cv["k2"], 0, 0]) if with_distortion else np.zeros(4)
    pts = board_points(tuple(b["pattern"]), (b["square_mm"], b["square_mm"]))
    proj, _ = cv2.projectPoints(pts, cv2.Rodrigues(np.array(b["rotation"]))[0], np.array(b["tvec_mm"]), k, dist)
    return proj.reshape(-1, 2)


def match(found, expected):
    if np.linalg.norm(found[0] - expected[0]) > np.linalg.norm(found[0] - expected[-1]):
        expected = expected[::-1]
    return np.linalg.norm(found - expected, axis=1)


@pytest.mark.parametrize("rotation,distortion", [((0, 0, 0), (0.0, 0.0)), ((22, -28, 6), (0.0, 0.0)),
                                                 ((-15, 20, -3), (-1.5, 2.0))])
def test_posed_board_corners_appear_where_the_stated_truth_projects_them(rotation, distortion):
    cam = camera(distortion=distortion)
    scene = SceneParams(objects=[board(0.33, (0.014, -0.006), rotation)])
    truth = ground_truth(cam, scene)
    found, _ = find_corners(central(cam, scene), (8, 6))
    err = match(found, opencv_projection(truth))
    assert err.max() < 0.2, err.max()
    pose = truth["objects"]["board"]["pose"]
    rx, ry, rz = np.radians(rotation)
    tilt = math.degrees(math.acos(math.cos(rx) * math.cos(ry)))  # the normal Rz Ry Rx ẑ against the axis
    assert pose["tilt_deg"] == pytest.approx(tilt, abs=0.05)  # the MLA rotation (0.03°) is about the axis
    if any(distortion):  # the distortion is really rendered: without it the corners would be off
        assert match(found, opencv_projection(truth, with_distortion=False)).max() > 1.0


def test_central_view_intrinsics_follow_the_thin_lens():
    for preset, f in (("9.40mm", 0.0094), ("18.80mm", 0.0188), ("28.21mm", 0.02821)):
        cam = camera(focal_preset=preset)
        assert cam.focal_length_m == f
        cv = ground_truth(cam, SceneParams(objects=[]))["central_view"]
        opt = optics(cam)
        # telecentric stop: the pinhole is the front focal point and fx = f / (pixel pitch · decoded spacing)
        assert cv["fx"] == pytest.approx(f / (cam.pixel_pitch_m * opt.spacing), rel=1e-9)
        assert cv["projection_centre_lens_frame_m"][2] == pytest.approx(f)
        w, h = cv["image_size"]
        horizontal = math.degrees(math.atan((cv["cx"] + 0.5) / cv["fx"]) + math.atan((w - 0.5 - cv["cx"]) / cv["fx"]))
        assert cv["fov_deg"]["horizontal"] == pytest.approx(horizontal, abs=1e-6)
    with pytest.raises(ValidationError, match="focal_preset 9.40mm sets focal_length_m = 0.0094"):
        CameraParams(focal_preset="9.40mm", focal_length_m=0.0188)


def test_yaw_turns_the_camera_about_the_central_projection_centre():
    """A fronto-parallel world board seen by a camera yawed by 2.5°: P = Ry(−ψ)(P_w − O) + O."""
    yaw = 2.5
    cam = camera(yaw_deg=yaw)
    scene = SceneParams(objects=[board(0.34, (0.0, 0.0))])
    truth = ground_truth(cam, scene)
    found, _ = find_corners(central(cam, scene), (8, 6))
    cv = truth["central_view"]
    psi = math.radians(-yaw)
    ry = np.array([[math.cos(psi), 0, math.sin(psi)], [0, 1, 0], [-math.sin(psi), 0, math.cos(psi)]])
    o = np.array([0, 0, cv["projection_centre_lens_frame_m"][2]])
    i, j = np.meshgrid(np.arange(1, 9), np.arange(1, 7))
    world = np.column_stack([(i.ravel() - 4.5) * SQUARE, (j.ravel() - 3.5) * SQUARE, np.full(48, 0.34)])
    cam_pts = (world - o) @ ry.T @ np.array(cv["rotation_lens_to_camera"]).T
    k = np.array([[cv["fx"], 0, cv["cx"]], [0, cv["fy"], cv["cy"]], [0, 0, 1.0]])
    proj, _ = cv2.projectPoints(cam_pts, np.zeros(3), np.zeros(3), k, np.zeros(4))
    err = match(found, proj.reshape(-1, 2))
    assert err.max() < 0.2, err.max()
    # the board moved left by ≈ fx·tan(ψ)
    assert found[:, 0].mean() == pytest.approx(cv["cx"] - cv["fx"] * math.tan(math.radians(yaw)), abs=1.0)


def test_step_edge_and_several_objects_on_one_plane():
    cam = camera()
    objs = [PlaneObject(name=f"label{i}", distance_m=0.25, centre_m=(x, 0.0), size_m=(0.012, 0.012),
                        texture=TextureSpec(kind="text", seed=i)) for i, x in enumerate((-0.02, 0.0, 0.02))]
    objs.append(PlaneObject(name="edge", distance_m=0.25, centre_m=(0.0, 0.012), size_m=(0.02, 0.006),
                            texture=TextureSpec(kind="edge", contrast=1.0, colour=(1, 1, 1))))
    scene = SceneParams(objects=objs)
    truth = ground_truth(cam, scene)
    alphas = {n: o["alpha"] for n, o in truth["objects"].items()}
    assert len(set(alphas.values())) == 1  # one depth plane, one α
    img = central(cam, scene).mean(axis=2)
    y0, y1, x0, x1 = truth["rois"]["edge"]
    row = img[(y0 + y1) // 2, x0:x1]
    cx = (x0 + x1 - 1) / 2  # the step is at the object's centre
    half = np.interp(0.5, row, np.arange(x0, x1))
    assert abs(half - cx) < 1.5 and row[:3].max() < 0.05 and row[-3:].min() > 0.95
