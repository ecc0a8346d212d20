"""Checkerboard corners and Zhang calibration: against a camera written in the test, the real F01 poses
against LFToolbox, and the bad inputs (no board, too few poses, fronto-parallel poses)."""

from __future__ import annotations

import shutil
import textwrap

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.model import make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph.testing import shared_data
from lfgraph_plugins.calibration.corners import BoardNotFound, board_points, find_corners
from lfgraph_plugins.calibration.lftoolbox_poses import read_calinfo
from lfgraph_plugins.calibration.stage import CheckerboardCorners, CornersParams
from lfgraph_plugins.calibration.zhang import CalibrationError, calibrate

# the camera of these tests (not the synthetic camera's): pinhole + Brown radial
FX, FY, CX, CY, K1, K2 = 610.0, 604.0, 161.3, 118.8, -0.21, 0.09
SIZE = (320, 240)


def rotation(rx_deg, ry_deg, rz_deg=0.0):
    rx, ry, rz = np.radians([rx_deg, ry_deg, rz_deg])
    a = np.array([[1, 0, 0], [0, np.cos(rx), -np.sin(rx)], [0, np.sin(rx), np.cos(rx)]])
    b = np.array([[np.cos(ry), 0, np.sin(ry)], [0, 1, 0], [-np.sin(ry), 0, np.cos(ry)]])
    c = np.array([[np.cos(rz), -np.sin(rz), 0], [np.sin(rz), np.cos(rz), 0], [0, 0, 1]])
    return c @ b @ a


def project(points_mm, rot, t_mm):
    """The stated model: X = R P + t; x = X/Z; x_d = x (1 + k1 r² + k2 r⁴); u = fx x_d + cx."""
    cam = points_mm @ rot.T + t_mm
    x, y = cam[:, 0] / cam[:, 2], cam[:, 1] / cam[:, 2]
    r2 = x * x + y * y
    f = 1 + K1 * r2 + K2 * r2 * r2
    return np.stack([FX * x * f + CX, FY * y * f + CY], axis=1)


PATTERN, SQUARE = (8, 6), (12.0, 12.0)
CENTRE = np.array([3.5 * 12.0, 2.5 * 12.0, 0.0])
POSES = [((-25, 5, 3), 330), ((20, -10, -4), 360), ((5, 28, 2), 340), ((-8, -26, 8), 380), ((15, 15, -6), 420),
         ((-18, -12, 1), 350), ((0, 0, 10), 400), ((28, 4, -2), 450)]


def pose(angles, distance):
    rot = rotation(*angles)
    return rot, np.array([0.0, 0.0, distance]) - rot @ CENTRE


def test_calibration_recovers_the_camera_from_exact_corners():
    board = board_points(PATTERN, SQUARE)
    corners = [project(board, *pose(a, d)) for a, d in POSES]
    cal = calibrate([board] * len(POSES), corners, SIZE)
    k = cal.camera_matrix
    assert k[0, 0] == pytest.approx(FX, rel=1e-4) and k[1, 1] == pytest.approx(FY, rel=1e-4)
    assert k[0, 2] == pytest.approx(CX, abs=0.05) and k[1, 2] == pytest.approx(CY, abs=0.05)
    assert cal.k1 == pytest.approx(K1, rel=2e-3) and cal.k2 == pytest.approx(K2, rel=2e-2)
    assert cal.rms < 1e-3
    centres = cal.board_centres([board] * len(POSES))
    np.testing.assert_allclose(centres[:, 2], [d for _, d in POSES], atol=0.05)
    tilt = [np.degrees(np.arccos(abs(rotation(*a)[2, 2]))) for a, _ in POSES]
    np.testing.assert_allclose(cal.tilts_deg(), tilt, atol=0.01)


def render_board(rot, t_mm, *, supersample=4, blur=0.7):
    """A checkerboard (9 × 7 squares of 12 mm, white margin) seen by the test camera, area-sampled."""
    w, h = SIZE
    s = supersample
    ys, xs = np.mgrid[0:h * s, 0:w * s]
    u, v = (xs + 0.5) / s - 0.5, (ys + 0.5) / s - 0.5
    # undistort pixel → normalised ray (fixed point on r), intersect the board plane
    xd, yd = (u - CX) / FX, (v - CY) / FY
    x, y = xd.copy(), yd.copy()
    for _ in range(30):
        r2 = x * x + y * y
        f = 1 + K1 * r2 + K2 * r2 * r2
        x, y = xd / f, yd / f
    n = rot[:, 2]
    depth = (n @ t_mm) / (n[0] * x + n[1] * y + n[2])
    pts = np.stack([x * depth, y * depth, depth], axis=-1) - t_mm
    local = pts @ rot  # board coordinates
    i = np.floor(local[..., 0] / SQUARE[0] + 1).astype(int)
    j = np.floor(local[..., 1] / SQUARE[1] + 1).astype(int)
    inside = (i >= 0) & (i < PATTERN[0] + 1) & (j >= 0) & (j < PATTERN[1] + 1)
    img = np.where(inside, ((i + j) % 2).astype(float), 1.0)
    img = img.reshape(h, s, w, s).mean(axis=(1, 3))
    return cv2.GaussianBlur(img, (0, 0), blur) * 0.8 + 0.1


def test_corners_are_found_where_the_camera_projects_them():
    board = board_points(PATTERN, SQUARE)
    rot, t = pose((20, -15, 4), 380)
    corners, _ = find_corners(render_board(rot, t), PATTERN)
    truth = project(board, rot, t)
    if np.linalg.norm(corners[0] - truth[0]) > np.linalg.norm(corners[0] - truth[-1]):
        truth = truth[::-1]
    err = np.linalg.norm(corners - truth, axis=1)
    assert err.max() < 0.1, err.max()


def test_no_board_names_the_capture():
    lf = make_light_field(np.random.default_rng(0).random((3, 3, 40, 60, 1)))
    ctx = StageContext(capture="pose-07", node="corners")
    with pytest.raises(BoardNotFound, match=r"capture pose-07: central view \(u=0, v=0\): no 8×6 inner-corner "
                                            r"checkerboard found in the 60×40 image"):
        CheckerboardCorners().run({"lf": lf}, CornersParams(), ctx)


def test_too_few_poses_and_fronto_parallel_poses_are_refused():
    board = board_points(PATTERN, SQUARE)
    two = [project(board, *pose(a, d)) for a, d in POSES[:2]]
    with pytest.raises(CalibrationError, match=r"2 pose\(s\) \(a, b\): calibrating fx, fy, cx, cy, k1, k2 needs "
                                               r"at least 3 views"):
        calibrate([board] * 2, two, SIZE, names=["a", "b"])
    flat = [project(board, *pose((0, 0, rz), d)) for rz, d in ((0, 300), (20, 350), (-30, 400), (45, 450))]
    names = ["p20", "p25", "p30", "p35"]
    with pytest.raises(CalibrationError, match=r"every board is \(nearly\) fronto-parallel — the focal length is "
                                               r"not observable: foreshortening p20 0\.00%, p25 0\.00%"):
        calibrate([board] * 4, flat, SIZE, names=names)


F01 = "calib_lytro_F01_checkerboard_jaramillo"


def test_real_f01_poses_agree_with_lftoolbox(tmp_path, monkeypatch):
    """All nine F01 boards found; distance within 1 mm after one axial offset and tilt within 1.5°."""
    data = shared_data(F01)
    ref = read_calinfo(data / "CalInfo.json")
    assert ref.names == ["raw10", "raw1", "raw2", "raw3", "raw4", "raw5", "raw6", "raw7", "raw8"]
    names = sorted(ref.names)
    assert main(["run", str(_f01_project(tmp_path, names, compare_with=data / "CalInfo.json")), "--no-progress"]) == 0
    cmp = xr.open_zarr(tmp_path / "work" / "_groups" / "f01" / "compare.zarr")
    assert cmp.sizes["pose"] == 9
    assert list(cmp["reference_pose"].values) == names  # each capture matched to its FileList entry
    assert float(np.abs(cmp["distance_diff_mm"]).max()) < 1.0
    assert float(np.abs(cmp["tilt_diff_deg"]).max()) < 1.5
    assert 20 < float(cmp["offset_mm"]) < 40  # the two models' camera centres differ along the axis
    cal = xr.open_zarr(tmp_path / "work" / "_groups" / "f01" / "calibration.zarr")
    assert float(cal["rms"]) < 0.5 and cal["reprojection_rms"].sizes["pose"] == 9


def _f01_project(tmp_path, names, pattern="[22, 19]", *, compare_with=None):
    """F01's thumbnails ``names`` as captures; corners → calibration over them, and with
    ``compare_with`` (a CalInfo.json) the LFToolbox comparison, each capture naming its pose."""
    data = shared_data(F01)
    pose = (lambda n: f", metadata: {{lftoolbox_pose: {n}}}") if compare_with else (lambda n: "")
    catalog = "captures:\n" + "".join(
        f"  f01-{n}: {{driver: image-file, args: {{path: '{data / (n + '__Decoded_Thumb.png')}'}}{pose(n)}}}\n"
        for n in names)
    (tmp_path / "catalog.yaml").write_text(catalog)
    compare = (f"  compare: {{plugin: lftoolbox-pose-comparison, group: f01, inputs: {{calibration: calibration}}, "
               f"params: {{calinfo: '{compare_with}'}}}}\n") if compare_with else ""
    (tmp_path / "pipeline.yaml").write_text(textwrap.dedent(f"""\
        catalog: catalog.yaml
        workdir: work
        groups:
          f01: {{glob: "f01-*", kind: checkerboard-poses}}
        stages:
          corners: {{plugin: checkerboard-corners, inputs: {{lf: source}}, params: {{pattern: {pattern}, square_mm: [4.0, 4.1]}}}}
          calibration: {{plugin: camera-calibration, group: f01, inputs: {{corners: corners}}}}
        """) + compare)
    return tmp_path / "pipeline.yaml"


def test_a_group_with_too_few_poses_is_a_located_config_error(tmp_path, capsys):
    assert main(["validate", str(_f01_project(tmp_path, ["raw1", "raw2"]))]) == 2
    err = capsys.readouterr().err
    assert "pipeline.yaml:7:" in err
    assert "stages.calibration.group: stage 'camera-calibration' needs at least 3 captures; group 'f01' has 2" in err


def test_a_board_not_found_fails_its_capture_and_skips_the_calibration(tmp_path, capsys):
    pipeline = _f01_project(tmp_path, ["raw1", "raw2", "raw3"])
    noise = (np.random.default_rng(0).random((48, 64)) * 255).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "blank.png"), noise)  # raw2 replaced by an image without a board
    (tmp_path / "catalog.yaml").write_text((tmp_path / "catalog.yaml").read_text().replace(
        str(shared_data(F01) / "raw2__Decoded_Thumb.png"), str(tmp_path / "blank.png")))
    assert main(["run", str(pipeline), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert ("FAILED f01-raw2/corners: BoardNotFound: capture f01-raw2: central view (u=0, v=0): no 22×19 inner-corner "
            "checkerboard found in the 64×48 image") in out
    assert not (tmp_path / "work" / "_groups" / "f01" / "calibration.zarr").exists()


def test_the_shipped_pipelines_hand_each_stage_the_metadata_it_reads():
    """Corners read the board geometry, the FOV stage its fov_board flag (stages declare their metadata keys)."""
    import warnings
    from pathlib import Path

    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        registry = load_plugins().registry
    root = Path(__file__).resolve().parents[3] / "pipelines"
    plan = compile_pipeline(root / "calibration.yaml", registry)
    assert plan.tasks[("calib-pose-01", "corners")].context.metadata["board"] == {"pattern": [8, 6], "square_mm": 6.5}
    assert plan.tasks[("_groups/f01", "f01-vs-lftoolbox")].context.member_metadata["f01-raw10"]["lftoolbox_pose"] == "raw10"
    plan = compile_pipeline(root / "depth-calibration.yaml", registry)
    fov = plan.tasks[("_groups/fov-1880", "fov-1880")].context.member_metadata
    assert [m for m, md in fov.items() if md.get("fov_board")] == ["fov-1880-1"]
    depth = plan.tasks[("_groups/sweep", "depth-cal")].context.member_metadata
    assert depth["sweep-27cm"]["distance_mm"] == 270
