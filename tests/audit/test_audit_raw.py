"""Audit (issue 3, raw lenslet decoding: "Must show" figures and bad inputs).

* Bad input through the real CLI: the existing CLI test covers wrong magic / truncated /
  sha1 mismatch only; the other named bad inputs (raw payload of the wrong size, metadata
  missing a required key, no matching white image, white image of another size, a grid that
  cannot be estimated) were tested on the kernels only. Here each goes through ``lfgraph run``
  on a real (synthetic-camera) LFR capture with its white-image folder: exit code 1, the cause
  in the FAILED line, the failing node and its dependents not complete, the earlier complete
  stores untouched. The truncated file must also say at which section / offset.
* Grid accuracy, PlenoptiCam pattern ``a``: the estimator meets 0.1 px there only after an
  offset is removed; an independent centroid (no lfgraph code) shows that the offset is in the
  fixture (a.png vs a.txt), not in the estimator.
* The Illum white-image metadata's geometry, rendered by the synthetic camera (default f/2)
  and recovered by the estimator: pitch and rotation against the real metadata, centres ≤ 0.1 px.
* Decode fidelity through the demo's own path (grid estimated by ``lenslet-grid`` from the
  white image, not the camera's true grid as in tests/test_decode_fidelity.py), scored where
  the *ideal* light field's weight says a sample exists: PSNR ≥ 30 dB over the inner 13×13.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from lfgraph import StageContext
from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.plugins.loading import load_plugins
from lfgraph.store.stores import is_complete, read_attrs
from lfgraph.testing import shared_data

# --- bad raw inputs through the CLI ---------------------------------------------------------------

PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  grid:
    plugin: lenslet-grid
    inputs: {raw: source}
  decode:
    plugin: lenslet-decode
    inputs: {raw: source, grid: grid}
    params: {contact_sheet: false}
"""
CATALOG = ("captures:\n  cap:\n    driver: lytro-lfr\n"
           "    args: {path: '{{ CATALOG_DIR }}/capture.LFR', white_images: '{{ CATALOG_DIR }}/whiteimages'}\n")
NODES = ("source", "grid", "decode")


@pytest.fixture(scope="module")
def good_capture(tmp_path_factory):
    """A small synthetic Illum capture written as real files, and a project that ran on it."""
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro

    base = tmp_path_factory.mktemp("lfr")
    reader = SyntheticLytro()
    params = reader.Params(size=(24, 32), seed=0, ideal_lf=False, camera={"noise": False})
    reader.run({}, params, StageContext(capture="cap", node="source", artifact_dir=base / "made"))
    proj = base / "proj"
    proj.mkdir()
    shutil.copy2(base / "made" / "capture.LFR", proj / "capture.LFR")
    shutil.copytree(base / "made" / "whiteimages", proj / "whiteimages")
    (proj / "catalog.yaml").write_text(CATALOG)
    (proj / "pipeline.yaml").write_text(PIPELINE)
    assert main(["run", str(proj / "pipeline.yaml"), "--no-progress"]) == 0
    return proj


def _rewrite_container(path: Path, *, metadata=None, raw=None) -> None:
    """Rewrite an LFR with valid sha1s but a changed metadata document or raw payload."""
    from lfgraph_plugins.lytro.container import read_container, sha1_ref, write_container

    c = read_container(path)
    md = json.dumps(metadata if metadata is not None else c.metadata).encode()
    pm = json.dumps(c.private_metadata).encode()
    payload = raw if raw is not None else c.raw_payload
    frame = {"metadataRef": sha1_ref(md), "privateMetadataRef": sha1_ref(pm), "imageRef": sha1_ref(payload)}
    write_container(path, {"frames": [{"frame": frame}]}, [md, pm, payload])


def _replace_white(proj: Path, *, serial=None, shape=None, value=None) -> None:
    from lfgraph_plugins.lytro.container import read_container
    from dataclasses import replace

    from lfgraph_plugins.lytro.illum_metadata import illum_white_image_metadata
    from lfgraph_plugins.lytro.illum_models import WHITE_IMAGE_LENS, IllumRawFormat
    from lfgraph_plugins.lytro.white_db import capture_keys, write_white_image

    c = read_container(proj / "capture.LFR")
    cap_serial, zoom, focus = capture_keys(c.metadata, c.private_metadata)
    old = next((proj / "whiteimages").glob("*.RAW"))
    h, w = shape or (c.metadata["image"]["height"], c.metadata["image"]["width"])
    image = np.full((h, w), 600 if value is None else value, np.uint16)
    if value is None:  # a white image with structure: the old one, cropped or padded
        from lfgraph_plugins.lytro.white_db import load_white_image, select_white_image

        src, _ = load_white_image(select_white_image(proj / "whiteimages", serial=cap_serial, zoom_step=zoom,
                                                     focus_step=focus))
        image[: min(h, src.shape[0]), : min(w, src.shape[1])] = src[:h, :w]
    shutil.rmtree(proj / "whiteimages")
    md = illum_white_image_metadata(serial=serial or cap_serial, raw=IllumRawFormat(width=w, height=h),
                                    lens=replace(WHITE_IMAGE_LENS, zoom_step=int(zoom), focus_step=int(focus)))
    write_white_image(proj / "whiteimages", old.stem, image=image, metadata=md)


def _damage(proj: Path, how: str) -> tuple[str, str]:
    """Break the capture; return (failing node, message regex)."""
    lfr = proj / "capture.LFR"
    if how == "raw payload of the wrong size":
        from lfgraph_plugins.lytro.container import read_container

        _rewrite_container(lfr, raw=read_container(lfr).raw_payload[:-5])
        return "source", r"capture\.LFR: raw image: payload is [\d,]+ bytes but a \d+×\d+ frame packed at 10 bits needs [\d,]+ bytes"
    if how == "metadata missing a required key":
        from lfgraph_plugins.lytro.container import read_container

        md = read_container(lfr).metadata
        del md["image"]["pixelFormat"]
        _rewrite_container(lfr, metadata=md)
        return "source", r"capture\.LFR: raw image metadata: missing required key 'image\.pixelFormat\.black'"
    if how == "truncated (section and offset)":
        from lfgraph_plugins.lytro.container import read_container

        c = read_container(lfr)
        raw = c.section(c.frame["imageRef"])
        lfr.write_bytes(lfr.read_bytes()[: raw.payload_offset + 100])
        return "source", (rf"capture\.LFR.*section {raw.index} at offset {raw.offset} \(LFC sha1-[0-9a-f]+\): "
                          rf"truncated payload: [\d,]+ bytes expected, 100 available")
    if how == "no matching white image":
        _replace_white(proj, serial="OTHER42")
        return "source", r"no white image for camera serial \S+ \(zoomStep .*focusStep .*\) in .*whiteimages: it holds 1 white image of serial\(s\) OTHER42"
    if how == "white image of another size":
        _replace_white(proj, shape=_other_size(proj))
        return "source", r"\.RAW is \d+×\d+ \(rows×cols\) but the raw frame is \d+×\d+"
    if how == "grid cannot be estimated (blank white)":
        _replace_white(proj, value=600)
        return "grid", r"no lenslet grid could be found: the image is constant"
    raise AssertionError(how)


def _other_size(proj: Path) -> tuple[int, int]:
    from lfgraph_plugins.lytro.container import read_container

    md = read_container(proj / "capture.LFR").metadata
    return md["image"]["height"], md["image"]["width"] + 8


CASES = ["raw payload of the wrong size", "metadata missing a required key", "truncated (section and offset)",
         "no matching white image", "white image of another size", "grid cannot be estimated (blank white)"]


@pytest.mark.parametrize("how", CASES)
def test_bad_raw_input_fails_with_its_message_and_touches_nothing(good_capture, tmp_path, capsys, how):
    proj = tmp_path / "proj"
    shutil.copytree(good_capture, proj)
    work = proj / "work"
    before = {n: read_attrs(work / "cap" / f"{n}.zarr") for n in NODES}
    assert all(a and a["lfgraph:complete"] for a in before.values())
    node, message = _damage(proj, how)
    capsys.readouterr()
    code = main(["run", str(proj / "pipeline.yaml"), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 1, out
    failed = [line for line in out.splitlines() if line.startswith("FAILED ")]
    assert len(failed) == 1 and failed[0].startswith(f"FAILED cap/{node}: "), out
    with capsys.disabled():
        print(f"\n[{how}] {failed[0]}")
    assert re.search(message, failed[0]), failed[0]
    # nothing the failed run would have produced is marked complete ...
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = compile_pipeline(proj / "pipeline.yaml", load_plugins().registry)
    downstream = NODES[NODES.index(node):]
    for n in downstream:
        task = plan.tasks[("cap", n)]
        assert not is_complete(task.store, task.fingerprint), n
        # ... and the earlier complete stores are untouched
        assert read_attrs(work / "cap" / f"{n}.zarr") == before[n], n
    assert not list(work.glob("cap/.*tmp*"))


# --- PlenoptiCam spot pattern a: the offset is in the fixture ----------------------------------

SPOTS = "raw_synthetic_plenopticam_synth_spots"
SPOT_PITCH = {"a": 142.857, "b": 66.667, "c": 21.164}


def _independent_centroids(img: np.ndarray, seeds: np.ndarray, half: int) -> np.ndarray:
    """Iterated, background-clipped intensity centroids in a (2·half+1)² window (pure numpy)."""
    yy, xx = np.mgrid[-half : half + 1, -half : half + 1]
    out = []
    for y, x in seeds:
        cy, cx = y, x
        for _ in range(8):
            iy, ix = int(round(cy)), int(round(cx))
            win = img[iy - half : iy + half + 1, ix - half : ix + half + 1].astype(np.float64)
            win = np.clip(win - np.percentile(win, 5), 0, None)
            cy, cx = iy + (win * yy).sum() / win.sum(), ix + (win * xx).sum() / win.sum()
        out.append((cy, cx))
    return np.array(out)


def test_spot_pattern_a_offset_is_in_the_fixture_not_the_estimator():
    from lfgraph_plugins.lenslet.estimate import estimate_grid

    offsets = {}
    for name, pitch in SPOT_PITCH.items():
        img = cv2.imread(str(shared_data(SPOTS, f"{name}.png")), cv2.IMREAD_GRAYSCALE)
        gt = np.loadtxt(shared_data(SPOTS, f"{name}.txt"))  # row col
        room = np.minimum.reduce([gt[:, 0], img.shape[0] - 1 - gt[:, 0], gt[:, 1], img.shape[1] - 1 - gt[:, 1]])
        seeds = gt[room >= pitch]  # ≥ 1 pitch from the border, as the existing test does
        indep = _independent_centroids(img, seeds, half=int(0.4 * pitch))
        offsets[name] = (indep - seeds).mean(axis=0)
        if name == "a":
            est = estimate_grid(img)
            d, idx = cKDTree(est.centres).query(indep)
            est_vs_indep = est.centres[idx] - indep
    print("independent centroid − fixture GT, mean (row, col):", {k: np.round(v, 3).tolist() for k, v in offsets.items()})
    assert np.all(offsets["a"] > 0.2)  # a.png's spots sit ≈ +0.3 px (both axes) off a.txt …
    assert np.abs(offsets["b"]).max() < 0.02 and np.abs(offsets["c"]).max() < 0.02  # … the others do not
    # and the estimator agrees with the independent centroids on a: no such offset of its own
    assert np.abs(est_vs_indep.mean(axis=0)).max() < 0.1
    assert np.sqrt(np.mean(np.sum(est_vs_indep**2, axis=1))) <= 0.15


# --- Illum geometry: real metadata → synthetic camera → estimator --------------------------------


def test_synthetic_camera_reproduces_and_estimator_recovers_the_illum_geometry():
    from lfgraph_plugins.lenslet.estimate import estimate_grid
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
    from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
    from lfgraph_plugins.synthetic_camera.render import render_capture

    doc = json.loads(shared_data("lytro_illum_whiteimage_metadata_imageio", "lenslet_whiteimage.TXT").read_text())
    dev = doc["master"]["picture"]["frameArray"][0]["frame"]["metadata"]["devices"]
    mla, pixel = dev["mla"], dev["sensor"]["pixelPitch"]
    pitch = mla["lensPitch"] / pixel * mla["scaleFactor"]["x"]  # 14.2857 px
    row_step = mla["lensPitch"] / pixel * math.sqrt(3) / 2 * mla["scaleFactor"]["y"]
    cam = camera_for_lenslets(80, 110, CameraParams(noise=False))  # the camera's defaults (f/2)
    true = optics(cam).grid
    assert true.kind == "hex"
    assert true.pitch_x == pytest.approx(pitch, abs=1e-6) and true.pitch_y == pytest.approx(row_step, abs=1e-4)
    assert true.rotation == pytest.approx(mla["rotation"], abs=1e-9)
    _, white, _ = render_capture(cam, SceneParams(objects=[], background=None))
    est = estimate_grid(white, kind="hex")
    m = est.model
    print(f"Illum geometry: pitch {m.pitch_x:.5f}/{m.pitch_y:.5f} (metadata {pitch:.5f}/{row_step:.5f}), "
          f"rotation {m.rotation:+.3e} (metadata {mla['rotation']:+.3e})")
    assert m.pitch_x == pytest.approx(pitch, abs=0.005) and m.pitch_y == pytest.approx(row_step, abs=0.005)
    assert abs(m.rotation - mla["rotation"]) < 0.1 * abs(mla["rotation"])  # within 10 % of −5.5e-4 rad
    # detected centres against the true lattice (≥ 1 pitch inside the frame)
    c = est.centres
    inside = np.all((c > true.pitch_x) & (c < np.array(white.shape) - true.pitch_x), axis=1)
    d = cKDTree(true.centres().reshape(-1, 2)).query(c[inside])[0]
    assert inside.sum() > 5000 and np.sqrt(np.mean(d**2)) <= 0.1


# --- decode fidelity through the estimated grid -------------------------------------------------


def test_decode_fidelity_with_the_estimated_grid_over_the_ideal_weight():
    from lfgraph_plugins.decode.stage import LensletDecode
    from lfgraph_plugins.lenslet.grid_model import GridModel
    from lfgraph_plugins.lenslet.stage import LensletGrid
    from lfgraph_plugins.synthetic_camera.ideal import ideal_light_field, ideal_weight
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro, resolve_camera

    with tempfile.TemporaryDirectory() as tmp:
        reader = SyntheticLytro()
        params = reader.Params(size=(60, 90), camera={"noise": True}, ideal_lf=False)
        ctx = StageContext(capture="synthetic", node="source", artifact_dir=Path(tmp) / "capture")
        raw = reader.run({}, params, ctx)
        grid = LensletGrid().run({"raw": raw}, LensletGrid.Params(), StageContext(
            capture="synthetic", node="grid", artifact_dir=Path(tmp) / "grid"))
        out = LensletDecode().run({"raw": raw, "grid": grid}, LensletDecode.Params(contact_sheet=False), ctx)
    assert grid.attrs["lenslet_grid"]["source"] == "white"
    model = GridModel.from_attrs(grid.attrs["lenslet_grid"])
    cam = resolve_camera(params)
    ideal, iw = ideal_light_field(cam, params.scene, grid=model), ideal_weight(cam, grid=model)
    lf = out["lf"].values
    assert lf.shape == ideal.shape and lf.shape[:2] == (15, 15)
    window = (slice(1, 14), slice(1, 14), slice(4, -4), slice(4, -4))  # inner 13×13, 4 px in
    valid = iw[window] > 0.5  # the ground truth decides which samples exist
    assert valid.mean() > 0.95
    err = (lf[window] - ideal[window])[valid].astype(np.float64)
    psnr = 10 * np.log10(1.0 / np.mean(err**2))
    print(f"decode fidelity, estimated grid, noise: PSNR {psnr:.2f} dB over {valid.mean():.1%} of the inner 13×13")
    assert psnr >= 30
