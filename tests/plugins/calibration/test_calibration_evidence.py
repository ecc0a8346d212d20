"""Calibration judges its evidence (issue 17, item 2): duplicate poses, tilts that do not separate focal
length from distance, and a reported uncertainty that covers the truth.

Truth from outside the code under test: the synthetic camera's closed-form K (``ground_truth``'s
``central_view``) for boards it renders; for the real F01 poses, LFToolbox's CalInfo.json (its tilts pick
the low-tilt poses, its poses confirm the nine-pose calibration).
"""

from __future__ import annotations

import itertools
import textwrap

import cv2
import numpy as np
import pytest
import yaml

from lfgraph.cli import main
from lfgraph.testing import shared_data
from lfgraph_plugins.calibration.corners import board_points, find_corners
from lfgraph_plugins.calibration.lftoolbox_poses import read_calinfo
from lfgraph_plugins.calibration.zhang import CalibrationError, calibrate

F01 = "calib_lytro_F01_checkerboard_jaramillo"
F01_BOARD = board_points((22, 19), (4.0, 4.1))


@pytest.fixture(scope="module")
def f01():
    """Corners of the nine real F01 thumbnails and LFToolbox's reference poses."""
    data = shared_data(F01)
    ref = read_calinfo(data / "CalInfo.json")
    corners, size = {}, None
    for name in ref.names:
        img = cv2.imread(str(data / f"{name}__Decoded_Thumb.png"), cv2.IMREAD_UNCHANGED).astype(float)
        corners[name], _ = find_corners(img, (22, 19))
        size = (img.shape[1], img.shape[0])
    return {"ref": ref, "corners": corners, "size": size, "data": data}


def _calibrate_f01(f01, names):
    return calibrate([F01_BOARD] * len(names), [f01["corners"][n] for n in names], f01["size"], names=list(names))


def test_four_low_tilt_f01_poses_are_refused_or_cover_the_nine_pose_answer(f01):
    """Every 4 of the 7 poses LFToolbox puts at < 13° tilt: refused, or fx within 3 σ (reported) of all nine's.

    Before: raw3, raw4, raw5, raw6 gave fx 1065 px ± 1 % (all nine: 543 px)."""
    ref = f01["ref"]
    every = _calibrate_f01(f01, ref.names)
    fx_all = every.camera_matrix[0, 0]
    low = [n for n, tilt in zip(ref.names, ref.tilts_deg) if tilt < 13.0]
    assert len(low) == 7
    outcomes = []
    for combo in itertools.combinations(low, 4):
        try:
            cal = _calibrate_f01(f01, combo)
        except CalibrationError as exc:
            assert all(n in str(exc) for n in combo), exc
            assert "tilted 20–40°" in str(exc)
            outcomes.append("refused")
            continue
        assert abs(cal.camera_matrix[0, 0] - fx_all) <= 3 * cal.intrinsics_std[0], (combo, cal.camera_matrix[0, 0])
        outcomes.append("covered")
    assert outcomes.count("refused") + outcomes.count("covered") == 35
    with pytest.raises(CalibrationError, match=r"raw3, raw4, raw5, raw6 do not separate focal length from distance: "
                                               r"Zhang's normal equations have condition \d+ \(at most 100\)"):
        _calibrate_f01(f01, ["raw3", "raw4", "raw5", "raw6"])


def test_nine_f01_poses_report_their_leave_one_out_spread(f01):
    """All nine: the reported σ is the jackknife's (≫ OpenCV's 0.9 px) and LFToolbox's distances lie inside it."""
    ref = f01["ref"]
    cal = _calibrate_f01(f01, ref.names)
    fx, sd = cal.camera_matrix[0, 0], cal.intrinsics_std
    assert 520 < fx < 570
    assert sd[0] >= cal.jackknife_std[0] > 10 * cal.fit_std[0]  # the residual-based σ was ~50× too small
    assert sd[0] < 0.10 * fx and cal.condition < 100
    from lfgraph_plugins.calibration.lftoolbox_poses import compare_poses

    cmp = compare_poses(cal.board_centres([F01_BOARD] * 9), cal.tilts_deg(), ref, list(range(9)))
    assert np.all(np.abs(cmp.distance_diff_mm) <= 3 * cal.distance_std)


def _f01_catalog(tmp_path, entries):
    data = shared_data(F01)
    (tmp_path / "catalog.yaml").write_text("captures:\n" + "".join(
        f"  {name}: {{driver: image-file, args: {{path: '{data / (stem + '__Decoded_Thumb.png')}'}}}}\n"
        for name, stem in entries))
    (tmp_path / "pipeline.yaml").write_text(textwrap.dedent("""\
        catalog: catalog.yaml
        workdir: work
        groups:
          f01: {glob: "f01-*", kind: checkerboard-poses}
        stages:
          corners: {plugin: checkerboard-corners, inputs: {lf: source}, params: {pattern: [22, 19], square_mm: [4.0, 4.1]}}
          calibration: {plugin: camera-calibration, group: f01, inputs: {corners: corners}}
        """))
    return tmp_path / "pipeline.yaml"


def test_three_copies_of_one_image_are_refused_naming_them(tmp_path, capsys):
    """Three catalog entries of raw2's image (before: "RMS 0.28 px over 3 poses", cx 66 px off)."""
    pipeline = _f01_catalog(tmp_path, [("f01-a", "raw2"), ("f01-b", "raw2"), ("f01-c", "raw2")])
    assert main(["run", str(pipeline), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert ("FAILED _groups/f01/calibration: CalibrationError: duplicate poses: f01-a, f01-b, f01-c show the board in "
            "the same place") in out
    assert "identical images, or a board that was not moved" in out
    assert not (tmp_path / "work" / "_groups" / "f01" / "calibration.zarr").exists()


def test_a_duplicate_among_distinct_poses_is_named(f01):
    names = ["raw1", "raw2", "raw10", "raw5", "raw5-again"]
    corners = [f01["corners"][n] for n in names[:4]] + [f01["corners"]["raw5"] + 0.01]
    with pytest.raises(CalibrationError, match=r"^duplicate poses: raw5, raw5-again show the board"):
        calibrate([F01_BOARD] * 5, corners, f01["size"], names=names)


# --- the synthetic camera: known K ----------------------------------------------------------------

@pytest.fixture(scope="module")
def synthetic():
    """Six of the calibration catalog's synthetic poses (20–80 cm, tilts ≤ 30°, k1 −0.34, k2 0.64),
    rendered as the camera's ideal central view (no raw/decode: fast), and the closed-form K;
    plus three low-tilt poses of the same camera (2–4°)."""
    from pathlib import Path

    from lfgraph_plugins.synthetic_camera.ideal import ground_truth, ideal_light_field
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets
    from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, SceneParams

    root = Path(__file__).resolve().parents[3]
    sources = yaml.safe_load((root / "calibration-catalog.yaml").read_text())["captures"]
    chosen = ["calib-pose-01", "calib-pose-03", "calib-pose-05", "calib-pose-07", "calib-pose-09", "calib-pose-11"]
    args = sources[chosen[0]]["args"]
    base = CameraParams(distortion=tuple(args["camera"]["distortion"]), noise=False, decode=DecodeGrid(n_views=1))
    cam = base if args["size"] == "full" else camera_for_lenslets(*args["size"], base)  # the central view alone
    scenes = {n: sources[n]["args"]["scene"] for n in chosen}
    squares = {n: sources[n]["metadata"]["board"]["square_mm"] for n in chosen}
    flat = yaml.safe_load(yaml.safe_dump(scenes["calib-pose-05"]))  # 40 cm, fronto-parallel
    for i, (rot, centre) in enumerate((([2, 0, 0], [0.01, 0.005]), ([0, 3, 0], [-0.01, 0.0]),
                                       ([-2, -3, 0], [0.0, -0.008]))):
        flat["objects"][0].update(rotation_deg=rot, centre_m=centre)
        scenes[f"flat-{i}"] = yaml.safe_load(yaml.safe_dump(flat))
        squares[f"flat-{i}"] = squares["calib-pose-05"]
    corners, truth = {}, None
    for name, scene in scenes.items():
        scene = SceneParams.model_validate(scene)
        truth = ground_truth(cam, scene)["central_view"]
        corners[name], _ = find_corners(ideal_light_field(cam, scene)[0, 0], (8, 6))
    boards = {n: board_points((8, 6), (sq, sq)) for n, sq in squares.items()}
    return {"corners": corners, "boards": boards, "truth": truth, "size": tuple(truth["image_size"]), "chosen": chosen}


def test_synthetic_poses_recover_k_within_the_reported_uncertainty(synthetic):
    """Every 5 of the 6 tilted poses: fx, cx, cy within 3 reported σ of the closed-form truth, σ < 2 % of fx."""
    truth = synthetic["truth"]
    for combo in itertools.combinations(synthetic["chosen"], 5):
        cal = calibrate([synthetic["boards"][n] for n in combo], [synthetic["corners"][n] for n in combo],
                        synthetic["size"], names=list(combo))
        k, sd = cal.camera_matrix, cal.intrinsics_std
        for est, name, s in ((k[0, 0], "fx", sd[0]), (k[0, 2], "cx", sd[2]), (k[1, 2], "cy", sd[3])):
            assert abs(est - truth[name]) <= 3 * s, (combo, name, est, truth[name], s)
        assert sd[0] < 0.02 * truth["fx"]


def test_synthetic_low_tilt_poses_are_refused(synthetic):
    """Three boards tilted 2–4° (truth fx known): refused naming them, not a confident wrong fx."""
    names = ["flat-0", "flat-1", "flat-2"]
    with pytest.raises(CalibrationError, match=r"^the poses flat-0, flat-1, flat-2 do not separate focal length from "
                                               r"distance: Zhang's normal equations have condition \d+ \(at most 100\)"):
        calibrate([synthetic["boards"][n] for n in names], [synthetic["corners"][n] for n in names],
                  synthetic["size"], names=names)
