"""White-image database (serial → zoom → focus) and the Illum metadata builders."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from lfgraph.testing import shared_data
from lfgraph_plugins.lytro.illum_metadata import (illum_picture_metadata, illum_private_metadata,
                                                  illum_white_image_metadata)
from lfgraph_plugins.lytro.illum_models import WHITE_IMAGE_LENS, WHITE_IMAGE_MLA, IllumLens, IllumRawFormat
from lfgraph_plugins.lytro.raw import raw_format
from lfgraph_plugins.lytro.white_db import (capture_keys, load_white_image, scan_white_images,
                                            select_white_image, write_white_image)

WHITE_TXT = ("lytro_illum_whiteimage_metadata_imageio", "lenslet_whiteimage.TXT")
H, W = 8, 12


def key_tree(node):
    """The key structure of a JSON document (dict keys, list lengths, leaf types as 'leaf')."""
    if isinstance(node, dict):
        return {k: key_tree(v) for k, v in node.items()}
    if isinstance(node, list):
        return [key_tree(v) for v in node]
    return "leaf"


def test_white_builder_reproduces_the_real_txt_exactly():
    real = json.loads(shared_data(*WHITE_TXT).read_text())
    built = illum_white_image_metadata(derivations=real["master"]["picture"]["derivationArray"])
    assert built == real and key_tree(built) == key_tree(real)
    other = illum_white_image_metadata(serial="SYN9", raw=IllumRawFormat(width=W, height=H),
                                       lens=replace(WHITE_IMAGE_LENS, zoom_step=5, focus_step=-7),
                                       mla=replace(WHITE_IMAGE_MLA, lens_pitch=1.4e-5, mla_rotation=0.01))
    assert key_tree(other)["master"]["picture"]["frameArray"] == key_tree(real)["master"]["picture"]["frameArray"]
    assert capture_keys(*_unwrap(other)) == ("SYN9", 5.0, -7.0)
    assert raw_format(other).shape == (H, W)


def _unwrap(doc):
    frame = doc["master"]["picture"]["frameArray"][0]["frame"]
    return frame["metadata"], frame["privateMetadata"]


def test_picture_builder_has_what_readers_need():
    md = illum_picture_metadata(raw=IllumRawFormat(width=W, height=H), lens=IllumLens(zoom_step=3, focus_step=4))
    assert capture_keys(md, illum_private_metadata(serial="S1")) == ("S1", 3.0, 4.0)
    fmt = raw_format(md)
    assert (fmt.shape, fmt.pattern, fmt.bits) == ((H, W), "GRBG", 10)
    assert md["algorithms"]["awb"]["computed"]["gain"] == md["image"]["color"]["whiteBalanceGain"]


@pytest.fixture
def db(tmp_path):
    """Serial A at zoom {0, 100} × focus {0, 50}; serial B at zoom 0 — each white a constant image."""
    folder = tmp_path / "whites"
    for serial, zoom, focus in [("A", 0, 0), ("A", 0, 50), ("A", 100, 0), ("A", 100, 50), ("B", 0, 0)]:
        md = illum_white_image_metadata(serial=serial, raw=IllumRawFormat(width=W, height=H),
                                        lens=replace(WHITE_IMAGE_LENS, zoom_step=zoom, focus_step=focus))
        value = {"A": 0, "B": 500}[serial] + zoom + focus
        write_white_image(folder / serial, f"w_{zoom}_{focus}", image=np.full((H, W), value, np.uint16),
                          metadata=md)
    return folder


@pytest.mark.parametrize("serial, zoom, focus, expect", [
    ("A", 10, 40, "A/w_0_50"),      # nearest zoom first (0), then nearest focus (50)
    ("A", 60, -999, "A/w_100_0"),   # zoom 60 is nearer 100 than 0, then focus 0
    ("A", 49, 26, "A/w_0_50"),
    ("b", 999, 999, "B/w_0_0"),     # only one for B; serial case-insensitive
])
def test_selection_serial_then_zoom_then_focus(db, serial, zoom, focus, expect):
    entry = select_white_image(db, serial=serial, zoom_step=zoom, focus_step=focus)
    assert entry.path.with_suffix("").relative_to(db).as_posix() == expect
    image, attrs = load_white_image(entry, shape=(H, W))
    assert image.dtype == np.uint16 and image.shape == (H, W)
    assert int(image[0, 0]) == {"A": 0, "B": 500}[serial.upper()] + entry.zoom_step + entry.focus_step
    assert attrs["serial"] == serial.upper() and attrs["bayer_pattern"] == "GRBG"
    assert json.loads(attrs["white_metadata"])["master"]["picture"]["frameArray"]


def test_no_matching_white_image_names_what_was_sought_and_what_exists(db):
    with pytest.raises(ValueError, match=r"no white image for camera serial C \(zoomStep -297, focusStep 309\) in "
                                         r".*whites: it holds 5 white images of serial\(s\) A, B: w_0_0\.RAW "
                                         r"\(serial A, zoom 0, focus 0\)"):
        select_white_image(db, serial="C", zoom_step=-297, focus_step=309)


def test_empty_and_missing_folders(tmp_path):
    with pytest.raises(ValueError, match="it holds no white images"):
        select_white_image(tmp_path, serial="A", zoom_step=0, focus_step=0)
    with pytest.raises(FileNotFoundError, match="white-image folder .*nope does not exist"):
        select_white_image(tmp_path / "nope", serial="A", zoom_step=0, focus_step=0)


def test_white_of_another_size_is_an_error(db):
    entry = select_white_image(db, serial="A", zoom_step=0, focus_step=0)
    with pytest.raises(ValueError, match=rf"white image .*w_0_0\.RAW is {H}×{W} \(rows×cols\) but the raw frame "
                                         r"is 5368×7728"):
        load_white_image(entry, shape=(5368, 7728))


def test_raw_of_wrong_size_for_its_txt(db):
    entry = select_white_image(db, serial="B", zoom_step=0, focus_step=0)
    entry.path.write_bytes(entry.path.read_bytes()[:-5])
    with pytest.raises(ValueError, match=r"w_0_0\.RAW: payload is 115 bytes but a 12×8 frame packed at 10 bits "
                                         r"needs 120 bytes"):
        load_white_image(entry)


def test_png_white_with_flat_json_sidecar(tmp_path):
    img = (np.arange(H * W).reshape(H, W) * 300).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "white1.png"), img)
    (tmp_path / "white1.json").write_text(json.dumps({"serialNumber": "P1", "zoomStep": 2, "focusStep": 3,
                                                      "black": 10}))
    cv2.imwrite(str(tmp_path / "orphan.png"), img)  # no sidecar: not an entry
    entries = scan_white_images(tmp_path)
    assert [e.path.name for e in entries] == ["white1.png"]
    image, attrs = load_white_image(select_white_image(tmp_path, serial="P1", zoom_step=0, focus_step=0))
    assert np.array_equal(image, img) and attrs["black"] == 10 and attrs["zoomStep"] == 2


def test_sidecar_missing_the_serial_names_the_key(tmp_path):
    md = illum_white_image_metadata(raw=IllumRawFormat(width=W, height=H))
    del md["master"]["picture"]["frameArray"][0]["frame"]["privateMetadata"]["camera"]
    write_white_image(tmp_path, "w", image=np.zeros((H, W), np.uint16), metadata=md)
    with pytest.raises(ValueError, match=r"w\.TXT: missing required key 'privateMetadata\.camera\.serialNumber'"):
        scan_white_images(tmp_path)


def test_the_builders_old_flat_keywords_still_work_with_a_warning():
    with pytest.warns(DeprecationWarning, match=r"illum_white_image_metadata\(\) with the flat keywords focus_step, "
                                                r"lens_pitch, width, zoom_step is deprecated"):
        old = illum_white_image_metadata(serial="S", width=W, zoom_step=5, focus_step=-7, lens_pitch=1.4e-5)
    new = illum_white_image_metadata(serial="S", raw=IllumRawFormat(width=W),
                                     lens=replace(WHITE_IMAGE_LENS, zoom_step=5, focus_step=-7),
                                     mla=replace(WHITE_IMAGE_MLA, lens_pitch=1.4e-5))
    assert json.dumps(old) == json.dumps(new)
    with pytest.warns(DeprecationWarning, match=r"illum_picture_metadata\(\) with the flat keywords iso, width"):
        old = illum_picture_metadata(width=W, iso=200)
    assert old["image"]["iso"] == 200 and old["image"]["width"] == W
    with pytest.raises(TypeError, match="unexpected keyword argument.*zoom\\b"):
        illum_picture_metadata(zoom=3)
