"""``lfgraph decode``: a small synthetic Illum LFR with its white images in a caldata tar, end to end
through the CLI, checked against the camera's ground truth and independent formulas; bad input."""

import csv
import json

import cv2
import numpy as np
import pytest
import xarray as xr
import yaml
from PIL import Image

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER

from capture_facts import FOCUS, N_VIEWS, SERIAL, ZOOM, retag

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")


def _srgb(x):
    """IEC 61966-2-1 encoding, written out here."""
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def _tenengrad(gray):
    """Mean squared Sobel gradient magnitude (seed paper eq. 12), from OpenCV's Sobel."""
    gx = cv2.Sobel(gray, cv2.CV_64F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_64F, 0, 1, ksize=3)
    return float(np.mean(gx ** 2 + gy ** 2))


def test_decode_writes_every_view_named_by_row_and_column(decoded, capsys):
    assert decoded["code"] == 0
    folder = decoded["out"] / "capture" / "views.files"
    expected = {f"view_{r:02d}_{c:02d}.png" for r in range(N_VIEWS) for c in range(N_VIEWS)}
    assert {p.name for p in folder.iterdir() if p.name != MARKER} == expected  # lfgraph's ownership marker aside
    lf = xr.open_zarr(decoded["out"] / "capture" / "decode.zarr")["lf"]
    assert lf.sizes["u"] == lf.sizes["v"] == N_VIEWS
    # view_RR_CC is view (u index RR, v index CC), 8-bit sRGB of the linear light field
    for r, c in ((7, 7), (3, 10), (11, 4)):
        png = cv2.cvtColor(cv2.imread(str(folder / f"view_{r:02d}_{c:02d}.png"), cv2.IMREAD_UNCHANGED), cv2.COLOR_BGR2RGB)
        assert png.dtype == np.uint8 and png.shape == (lf.sizes["y"], lf.sizes["x"], 3)
        want = np.round(_srgb(lf.isel(u=r, v=c).values.astype(np.float64)) * 255)
        assert np.abs(png.astype(float) - want).max() <= 1
    # the view offsets: row 7 of 15 is the centre, u = 0
    assert float(lf["u"][7]) == 0 and float(lf["v"][0]) == -7


def test_refocused_at_each_objects_alpha_is_sharpest_there(decoded, capture):
    folder = decoded["out"] / "capture" / "refocused.files"
    files = sorted(folder.glob("*.png"))
    assert len(files) == len(decoded["alphas"])
    images = []
    for f, alpha in zip(files, decoded["alphas"]):
        assert f"alpha{alpha:+.3f}" in f.name
        images.append(cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2GRAY).astype(np.float64))
    for i, (name, obj) in enumerate(capture["truth"]["objects"].items()):
        y0, y1, x0, x1 = obj["roi"]
        sharp = [_tenengrad(img[y0:y1, x0:x1]) for img in images]
        assert int(np.argmax(sharp)) == i, (name, sharp)
        others = [s for j, s in enumerate(sharp) if j != i]
        assert sharp[i] > 3 * max(others), (name, sharp)  # measured 6–14×


def test_depth_map_of_each_object_matches_its_true_alpha(decoded, capture):
    # --depth: the per-pixel α map; truth = the synthetic camera's α at each object's distance
    depth = xr.open_zarr(decoded["out"] / "capture" / "depth.zarr")
    alpha = depth["alpha_map"].values
    for name, obj in capture["truth"]["objects"].items():
        y0, y1, x0, x1 = obj["roi"]
        inner = alpha[y0 + 6 : y1 - 6, x0 + 6 : x1 - 6]
        assert abs(float(np.median(inner)) - obj["alpha"]) < 0.05, (name, float(np.median(inner)), obj["alpha"])
    assert (decoded["out"] / "capture" / "depth.files" / "alpha_map.png").exists()


def test_gifs_have_one_frame_per_alpha_and_per_walk_step(decoded):
    folder = decoded["out"] / "capture" / "gif.files"
    sweep = Image.open(folder / "refocus_sweep.gif")
    assert sweep.n_frames == len(np.arange(-2.0, 2.0 + 1e-9, 0.2))  # the sweep −2 : 0.2 : 2
    wiggle = Image.open(folder / "wiggle.gif")
    assert wiggle.n_frames == 24
    lf = xr.open_zarr(decoded["out"] / "capture" / "decode.zarr")["lf"]
    assert sweep.size == wiggle.size == (lf.sizes["x"], lf.sizes["y"])
    # frame 0 of the walk is at angle 0: offset (0, +r) with r = 0.6·7 → the view at v = +4, u = 0
    wiggle.seek(0)
    frame = np.asarray(wiggle.convert("RGB"), dtype=float)
    want = np.round(_srgb(lf.sel(u=0.0, v=4.0).values.astype(np.float64)) * 255)
    other = np.round(_srgb(lf.sel(u=0.0, v=-4.0).values.astype(np.float64)) * 255)
    assert np.abs(frame - want).mean() < 0.5 * np.abs(frame - other).mean()


def test_rois_results_csv_and_the_white_image_chosen(decoded, capture, capsys):
    out = decoded["out"]
    with (out / "results.csv").open() as f:
        rows = {r["roi"]: r for r in csv.DictReader(f)}
    for name, obj in capture["truth"]["objects"].items():
        assert rows[name]["status"] == "ok"
        assert abs(float(rows[name]["search.alpha_refined"]) - obj["alpha"]) < 0.1
    source = xr.open_zarr(out / "capture" / "source.zarr")
    chosen = source.attrs["white_image"]
    assert chosen["file"].endswith("caldata-SYNTH-ILLUM-0001.tar/unitdata/MOD_0001.RAW")
    assert (chosen["serial"], chosen["zoomStep"], chosen["focusStep"]) == (SERIAL, ZOOM, FOCUS)
    assert source["white"].values.max() > 0  # not one of the black decoys
    assert not list(out.rglob("*.RAW"))  # read in place: nothing extracted


def test_pipeline_yaml_runs_again_and_reuses_everything(decoded, capsys):
    capsys.readouterr()
    pipeline = decoded["out"] / "decode.pipeline.yaml"
    assert main(["run", str(pipeline), "--no-progress"]) == 0
    n_nodes = len(yaml.safe_load(pipeline.read_text())["stages"]) + 1  # + the source
    assert f"0 computed, {n_nodes} reused, 0 failed" in capsys.readouterr().out
    # --print-pipeline prints the same pipeline and runs nothing
    assert main(decoded["argv"] + ["--print-pipeline"]) == 0
    printed = capsys.readouterr().out
    assert pipeline.read_text() in printed and (decoded["out"] / "decode.catalog.yaml").read_text() in printed


def test_white_folder_and_guessing_by_magic_bytes(capture, tmp_path, capsys):
    """A capture renamed to .bin is still recognised by its LFP magic; --print-pipeline names the folder."""
    renamed = tmp_path / "shot.bin"
    renamed.write_bytes(capture["lfr"].read_bytes())
    (tmp_path / "notes.txt").write_text("not a capture")
    code = main(["decode", str(tmp_path), "--white", str(capture["white_dir"]), "--out", str(tmp_path / "o"),
                 "--print-pipeline"])
    out = capsys.readouterr().out
    assert code == 0
    assert "driver: lytro-lfr" in out and str(renamed) in out and "notes" not in out
    assert f"white_images: {capture['white_dir']}" in out
    assert not (tmp_path / "o").exists()  # printing writes nothing


# --- bad input: one clear error naming the path, exit code 2, nothing written -------------------

def _fails(argv, capsys, out):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists() or not list(out.rglob("*.zarr")), "nothing may be written"
    return err


def test_file_no_reader_opens(tmp_path, capsys):
    junk = tmp_path / "junk.LFR"
    junk.write_bytes(b"this is not a light field" * 10)
    err = _fails(["decode", str(junk), "--out", str(tmp_path / "o")], capsys, tmp_path / "o")
    assert f"{junk}: no installed reader can open this file" in err and "lytro-lfr" in err


def test_truncated_capture(capture, tmp_path, capsys):
    data = capture["lfr"].read_bytes()
    cut = tmp_path / "cut.LFR"
    cut.write_bytes(data[: len(data) // 3])  # the LFP magic is there, the raw section is not whole
    # its reader is known by the magic; reading fails when the node runs: exit 1, nothing complete
    assert main(["decode", str(cut), "--out", str(tmp_path / "o"), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert f"FAILED cut/source: LytroFormatError: {cut}: section" in out and "truncated payload" in out
    assert "nothing (it failed: see above)" in out
    assert not list((tmp_path / "o").rglob("*.zarr"))


def test_glob_matching_nothing(tmp_path, capsys):
    pattern = str(tmp_path / "*.LFR")
    err = _fails(["decode", pattern, "--out", str(tmp_path / "o")], capsys, tmp_path / "o")
    assert f"{pattern}: no file or folder matches this pattern" in err


def test_white_folder_without_the_cameras_white_image(capture, tmp_path, capsys):
    folder = tmp_path / "whites"
    folder.mkdir()
    (folder / "MOD_0000.RAW").write_bytes(capture["white_raw"])
    (folder / "MOD_0000.TXT").write_bytes(retag(capture["white_txt"], serial="B5143301610"))
    err = _fails(["decode", str(capture["lfr"]), "--white", str(folder), "--out", str(tmp_path / "o")], capsys,
                 tmp_path / "o")
    assert f"no white image for camera serial {SERIAL} (zoomStep {ZOOM}, focusStep {FOCUS}) in {folder}" in err
    assert "serial(s) B5143301610" in err and "MOD_0000.RAW (serial B5143301610, zoom -1040, focus -300)" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("damage", ["garbage", "truncated"])
def test_corrupt_caldata_tar(capture, tmp_path, capsys, damage):
    data = capture["tar"].read_bytes()
    bad = tmp_path / f"caldata-{SERIAL}.tar"
    bad.write_bytes(b"\x00garbage" * 4096 if damage == "garbage" else data[: len(data) // 2])
    err = _fails(["decode", str(capture["lfr"]), "--white", str(bad), "--out", str(tmp_path / "o")], capsys,
                 tmp_path / "o")
    expected = "not a readable tar archive" if damage == "garbage" else "corrupt or truncated tar archive"
    assert f"{bad}: {expected}" in err


def test_unwritable_out(capture, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    out = blocker / "out"
    err = _fails(["decode", str(capture["lfr"]), "--out", str(out)], capsys, out)
    assert f"--out {out}: cannot write there: {blocker} is a file, not a folder" in err


def test_bad_refocus_and_rois(capture, tmp_path, capsys):
    err = _fails(["decode", str(capture["lfr"]), "--out", str(tmp_path / "o"), "--refocus", "near"], capsys,
                 tmp_path / "o")
    assert "--refocus 'near': not 'sweep'" in err
    rois = tmp_path / "rois.yaml"
    rois.write_text("lion: [1, 2, 3]\n")
    err = _fails(["decode", str(capture["lfr"]), "--out", str(tmp_path / "o"), "--rois", str(rois)], capsys,
                 tmp_path / "o")
    assert f"--rois {rois}: ROI 'lion' must be [y0, y1, x0, x1]" in err


def test_unknown_reader_and_a_reader_that_takes_no_white(capture, tmp_path, capsys):
    err = _fails(["decode", str(capture["lfr"]), "--out", str(tmp_path / "o"), "--reader", "lytro-lrf"], capsys,
                 tmp_path / "o")
    assert "--reader: unknown driver 'lytro-lrf'; did you mean 'lytro-lfr'?" in err
    err = _fails(["decode", str(capture["lfr"]), "--out", str(tmp_path / "o"), "--reader", "rawpy",
                  "--white", str(capture["white_dir"])], capsys, tmp_path / "o")
    assert f"{capture['lfr']}: reader 'rawpy' takes no white images" in err


def test_views_as_16_bit_linear_tiff(tmp_path):
    import tifffile

    from lfgraph_plugins.export.views import write_views

    lf = np.random.default_rng(0).random((3, 2, 4, 5, 3)).astype(np.float32)
    names = write_views(tmp_path, lf, fmt="tiff")
    assert names == [f"view_{r:02d}_{c:02d}.tif" for r in range(3) for c in range(2)]
    back = tifffile.imread(tmp_path / "view_02_01.tif")
    assert back.dtype == np.uint16 and back.shape == (4, 5, 3)
    np.testing.assert_array_equal(back, np.round(lf[2, 1].astype(np.float64) * 65535).astype(np.uint16))
