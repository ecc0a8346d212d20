"""Readers lytro-lfr, raw-image and rawpy: datasets, attrs and their error messages."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from lfgraph import StageContext
from lfgraph.model import RAW_DIMS, RAW_VAR
from lfgraph.testing import shared_data
from lfgraph_plugins.lytro.container import LytroFormatError, sha1_ref, write_container, write_lfr
from lfgraph_plugins.lytro.illum_metadata import (illum_picture_metadata, illum_private_metadata,
                                                  illum_white_image_metadata)
from lfgraph_plugins.lytro.illum_models import WHITE_IMAGE_LENS, IllumLens, IllumRawFormat
from lfgraph_plugins.lytro.readers import LytroLfrReader, RawImageReader, RawpyReader
from lfgraph_plugins.lytro.white_db import write_white_image

H, W = 16, 24


def white_lens(zoom: int, focus: int) -> IllumLens:
    return replace(WHITE_IMAGE_LENS, zoom_step=zoom, focus_step=focus)


def run(reader_cls, tmp_path, **args):
    reader = reader_cls()
    params = reader.Params(**args)
    ctx = StageContext(capture="c", node="source", catalog_dir=tmp_path)
    return reader.run({}, params, ctx), reader.source_files(params, ctx)


@pytest.fixture
def capture(tmp_path):
    rng = np.random.default_rng(0)
    mosaic = rng.integers(64, 1024, (H, W), dtype=np.uint16)
    md = illum_picture_metadata(raw=IllumRawFormat(width=W, height=H), lens=IllumLens(zoom_step=120, focus_step=-40))
    write_lfr(tmp_path / "cap.LFR", metadata=md, raw=mosaic, private_metadata=illum_private_metadata(serial="SN1"))
    for zoom in (0, 100, 200):
        wmd = illum_white_image_metadata(serial="SN1", raw=IllumRawFormat(width=W, height=H), lens=white_lens(zoom, -40))
        write_white_image(tmp_path / "whites", f"z{zoom}", image=np.full((H, W), 500 + zoom, np.uint16),
                          metadata=wmd)
    return mosaic, md


def test_lytro_lfr_reader(tmp_path, capture):
    mosaic, md = capture
    ds, files = run(LytroLfrReader, tmp_path, path="cap.LFR")  # relative to the catalog folder
    assert ds[RAW_VAR].dims == RAW_DIMS and ds[RAW_VAR].dtype == np.uint16
    assert np.array_equal(ds[RAW_VAR].values, mosaic)
    a = ds.attrs
    assert a["bayer_pattern"] == "GRBG" and a["bit_depth"] == 10
    assert a["black"] == [[64.0] * 2] * 2 and a["white"] == [[1023.0] * 2] * 2
    assert a["camera"] == {"make": "Lytro, Inc.", "model": "ILLUM", "firmware": "1.1.1 (23)", "serial": "SN1"}
    assert a["lens"]["zoomStep"] == 120 and json.loads(a["camera_metadata"]) == md
    assert len(a["container"]["unused_sections"]) == 8  # thumbnail + 7 padding sections
    assert files == [tmp_path / "cap.LFR"] and "white" not in ds
    assert a["lenslet_hint"]["kind"] == "hex" and a["lenslet_hint"]["pitch"] == pytest.approx(2e-5 / 1.4e-6)
    json.dumps(a)  # attrs are JSON-serialisable


def test_lytro_lfr_reader_adds_the_matching_white(tmp_path, capture):
    ds, files = run(LytroLfrReader, tmp_path, path=str(tmp_path / "cap.LFR"), white_images=str(tmp_path / "whites"))
    assert ds["white"].dims == RAW_DIMS and int(ds["white"].values[0, 0]) == 600  # zoom 120 → z100
    assert ds.attrs["white_image"]["zoomStep"] == 100 and ds["white"].attrs["serial"] == "SN1"
    assert [f.name for f in files] == ["cap.LFR", "z100.RAW", "z100.TXT"]


def test_lytro_lfr_reader_errors(tmp_path, capture):
    wmd = illum_white_image_metadata(serial="SN1", raw=IllumRawFormat(width=W + 4, height=H), lens=white_lens(120, -40))
    write_white_image(tmp_path / "big", "w", image=np.zeros((H, W + 4), np.uint16), metadata=wmd)
    with pytest.raises(ValueError, match=rf"w\.RAW is {H}×{W + 4} \(rows×cols\) but the raw frame is {H}×{W}"):
        run(LytroLfrReader, tmp_path, path="cap.LFR", white_images="big")
    wmd = illum_white_image_metadata(serial="XX7", raw=IllumRawFormat(width=W, height=H), lens=white_lens(0, 0))
    write_white_image(tmp_path / "other", "w", image=np.zeros((H, W), np.uint16), metadata=wmd)
    with pytest.raises(ValueError, match=r"no white image for camera serial SN1 \(zoomStep 120, focusStep -40\) "
                                         r"in .*other: it holds 1 white image of serial\(s\) XX7"):
        run(LytroLfrReader, tmp_path, path="cap.LFR", white_images="other")
    # a raw payload of the wrong size, and metadata missing a required key, inside a container
    md = illum_picture_metadata(raw=IllumRawFormat(width=W, height=H))
    raw = b"\0" * (W * H * 5 // 4 - 5)
    toc = {"frames": [{"frame": {"metadataRef": sha1_ref(json.dumps(md).encode()), "imageRef": sha1_ref(raw)}}]}
    write_container(tmp_path / "short.LFR", toc, [json.dumps(md).encode(), raw])
    with pytest.raises(ValueError, match=rf"short\.LFR: raw image: payload is 475 bytes but a {W}×{H} frame "
                                         r"packed at 10 bits needs 480 bytes"):
        run(LytroLfrReader, tmp_path, path="short.LFR")
    del md["image"]["pixelFormat"]
    raw = b"\0" * (W * H * 5 // 4)
    toc = {"frames": [{"frame": {"metadataRef": sha1_ref(json.dumps(md).encode()), "imageRef": sha1_ref(raw)}}]}
    write_container(tmp_path / "nokey.LFR", toc, [json.dumps(md).encode(), raw])
    with pytest.raises(ValueError, match=r"nokey\.LFR: raw image metadata: missing required key "
                                         r"'image\.pixelFormat\.black' or 'image\.rawDetails\.pixelFormat\.black'"):
        run(LytroLfrReader, tmp_path, path="nokey.LFR")
    processed = shared_data("lytro_lfp_containers_python-lfp-reader", "IMG_0002-dm.lfp")
    with pytest.raises(LytroFormatError, match="IMG_0002-dm.lfp: no raw frame"):
        run(LytroLfrReader, tmp_path, path=str(processed))


def test_raw_image_reader_on_real_raw_white_dark():
    folder = shared_data("raw_plenoptomos_letters_ULF_M1")
    ds, files = run(RawImageReader, folder, path="letters_ULF_M1.png", white="letters_ULF_M1_white.png",
                    dark="letters_ULF_M1_dark.png")
    for var in ("raw", "white", "dark"):
        assert ds[var].dims == RAW_DIMS and ds[var].shape == (960, 1280) and ds[var].dtype == np.uint8
    assert np.array_equal(ds["raw"].values, cv2.imread(str(folder / "letters_ULF_M1.png"), cv2.IMREAD_UNCHANGED))
    assert ds.attrs["bayer_pattern"] == "mono" and ds.attrs["bit_depth"] == 8
    assert ds.attrs["white"] == [[255.0] * 2] * 2 and len(files) == 3


def test_raw_image_reader_on_a_real_f01_lenslet_jpeg():
    folder = shared_data("raw_tao2013_lytroF01_lenslet_jpeg")
    ds, _ = run(RawImageReader, folder, path="IMG_2.jpg", bayer="BGGR")
    assert ds["raw"].shape == (3280, 3280) and ds["raw"].dtype == np.uint8
    assert ds.attrs["bayer_pattern"] == "BGGR"


def test_raw_image_reader_16bit_tiff_bayer_and_levels():
    folder = shared_data("raw_napari_lf_microscopy", "GUVExperim1")
    ds, _ = run(RawImageReader, folder, path="Lightfield_GUVExperim1.tif", white="Radiometry_GUVExperim1.tif",
                bayer="RGGB", black_level=[1, 2, 3, 4], white_level=4095, bit_depth=12)
    assert ds["raw"].dtype == np.uint16 and ds["raw"].shape == (436, 436)
    assert ds.attrs["black"] == [[1.0, 2.0], [3.0, 4.0]] and ds.attrs["bit_depth"] == 12


def test_raw_image_reader_errors(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((10, 12), np.uint8))
    cv2.imwrite(str(tmp_path / "w.png"), np.zeros((10, 13), np.uint8))
    rgb = np.zeros((10, 12, 3), np.uint8)
    rgb[..., 2] = 200
    cv2.imwrite(str(tmp_path / "rgb.png"), rgb)
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\nxx")
    with pytest.raises(ValueError, match=r"white frame .*w\.png is 10×13 \(rows×cols\) but the raw image .*a\.png is 10×12"):
        run(RawImageReader, tmp_path, path="a.png", white="w.png")
    with pytest.raises(ValueError, match=r"rgb\.png: raw image has 3 channels; .*to_gray"):
        run(RawImageReader, tmp_path, path="rgb.png")
    ds, _ = run(RawImageReader, tmp_path, path="rgb.png", to_gray=True)
    assert int(ds["raw"].values[0, 0]) == round(0.299 * 200)  # red channel weighted
    with pytest.raises(ValueError, match=r"bad\.png: cannot decode image \(truncated or corrupt\)"):
        run(RawImageReader, tmp_path, path="bad.png")
    with pytest.raises(FileNotFoundError, match=r"nope\.png: no such file"):
        run(RawImageReader, tmp_path, path="nope.png")


def write_dng(path, mosaic, *, cfa=(1, 0, 2, 1), black=(60, 62, 64, 66), white=1023):
    """A minimal uncompressed CFA DNG (tags LibRaw needs), written with tifffile."""
    import tifffile

    identity = tuple(v for i in range(9) for v in ((10000 if i % 4 == 0 else 0), 10000))
    tags = [(33421, "H", 2, (2, 2), True), (33422, "B", 4, bytes(cfa), True),    # CFA repeat dim, pattern
            (50706, "B", 4, (1, 4, 0, 0), True), (50707, "B", 4, (1, 1, 0, 0), True),  # DNG versions
            (50708, "s", 0, "lfgraph synthetic", True),                          # UniqueCameraModel
            (50713, "H", 2, (2, 2), True), (50714, "H", 4, black, True),         # BlackLevel per site
            (50717, "H", 1, white, True), (50721, "2i", 9, identity, True),      # WhiteLevel, ColorMatrix1
            (50778, "H", 1, 21, True), (50728, "2I", 3, (1, 2, 1, 1, 1, 2), True)]  # illuminant, AsShotNeutral
    tifffile.imwrite(path, mosaic, photometric=32803, extratags=tags, compression=None, subfiletype=0)


@pytest.mark.parametrize("cfa, pattern", [((1, 0, 2, 1), "GRBG"), ((0, 1, 1, 2), "RGGB"), ((2, 1, 1, 0), "BGGR")])
def test_rawpy_reader_on_a_dng(tmp_path, cfa, pattern):
    mosaic = np.random.default_rng(3).integers(64, 1024, (32, 48), dtype=np.uint16)
    write_dng(tmp_path / "x.dng", mosaic, cfa=cfa)
    ds, files = run(RawpyReader, tmp_path, path="x.dng")
    assert np.array_equal(ds["raw"].values, mosaic) and ds["raw"].dims == RAW_DIMS
    assert ds.attrs["bayer_pattern"] == pattern
    assert ds.attrs["black"] == [[60.0, 62.0], [64.0, 66.0]]  # DNG BlackLevel is per site
    assert ds.attrs["white"] == [[1023.0] * 2] * 2 and ds.attrs["bit_depth"] == 10
    gains = {"R": 2.0, "G": 1.0, "B": 2.0}  # 1 / AsShotNeutral
    assert ds.attrs["white_balance"] == [[gains[pattern[0]], gains[pattern[1]]],
                                         [gains[pattern[2]], gains[pattern[3]]]]
    assert files == [tmp_path / "x.dng"]


def test_rawpy_reader_errors(tmp_path):
    (tmp_path / "junk.dng").write_bytes(b"II*\0junk")
    with pytest.raises(ValueError, match=r"junk\.dng: LibRaw cannot open it"):
        run(RawpyReader, tmp_path, path="junk.dng")
