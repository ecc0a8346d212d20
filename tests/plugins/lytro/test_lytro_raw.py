"""Lytro raw payloads: bit packing against the byte formulas, mosaic and levels from metadata."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from lfgraph.testing import shared_data
from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata
from lfgraph_plugins.lytro.illum_models import IllumPictureSettings, IllumRawFormat
from lfgraph_plugins.lytro.bitpack import pack_10bit, pack_raw, unpack_10bit, unpack_12bit, unpack_raw
from lfgraph_plugins.lytro.raw import bayer_pattern, raw_format

WHITE_TXT = ("lytro_illum_whiteimage_metadata_imageio", "lenslet_whiteimage.TXT")


def ref_unpack_10(payload: bytes) -> list[int]:
    """Byte-by-byte formula: pixel k of a group = (byte k << 2) | ((byte 4 >> 2k) & 3)."""
    out = []
    for g in range(0, len(payload), 5):
        b = payload[g:g + 5]
        out += [(b[k] << 2) | ((b[4] >> (2 * k)) & 3) for k in range(4)]
    return out


def ref_unpack_12(payload: bytes) -> list[int]:
    out = []
    for g in range(0, len(payload), 3):
        b0, b1, b2 = payload[g:g + 3]
        out += [(b0 << 4) | (b1 >> 4), ((b1 & 0xF) << 8) | b2]
    return out


def test_10bit_unpack_matches_byte_formula():
    payload = bytes(np.random.default_rng(0).integers(0, 256, 6 * 8 * 5 // 4, dtype=np.uint8))
    img = unpack_10bit(payload, width=8, height=6)
    assert img.dtype == np.uint16 and img.shape == (6, 8)
    assert img.reshape(-1).tolist() == ref_unpack_10(payload)
    # a hand-made group: bytes 0x01 0x02 0x03 0x04, low bits 0b11_10_01_00
    assert unpack_10bit(bytes([1, 2, 3, 4, 0b11100100]), width=4, height=1).tolist() == [[4, 9, 14, 19]]


def test_12bit_unpack_matches_byte_formula():
    payload = bytes(np.random.default_rng(1).integers(0, 256, 4 * 6 * 3 // 2, dtype=np.uint8))
    img = unpack_12bit(payload, width=6, height=4)
    assert img.reshape(-1).tolist() == ref_unpack_12(payload)
    assert unpack_12bit(bytes([0xAB, 0xCD, 0xEF]), width=2, height=1).tolist() == [[0xABC, 0xDEF]]


@pytest.mark.parametrize("bits, endian", [(10, "little"), (12, "big"), (16, "little"), (16, "big")])
def test_pack_unpack_round_trip_exact(bits, endian):
    img = np.random.default_rng(bits).integers(0, 1 << bits, (12, 20), dtype=np.uint16)
    img[0, :4] = [0, (1 << bits) - 1, 1, (1 << bits) - 2]
    payload = pack_raw(img, bits=bits, endianness=endian)
    assert len(payload) == img.size * bits // 8
    assert np.array_equal(unpack_raw(payload, width=20, height=12, bits=bits, endianness=endian), img)


def test_full_illum_frame_round_trips():
    """A whole Illum payload (speed is in benchmarks/bench_decode.py's read step)."""
    payload = np.random.default_rng(2).integers(0, 256, 51_854_880, dtype=np.uint8).tobytes()
    img = unpack_10bit(payload, width=7728, height=5368)
    assert img.shape == (5368, 7728)
    assert img[100, 200:208].tolist() == ref_unpack_10(payload[(100 * 7728 + 200) * 5 // 4:][:10])
    assert pack_10bit(img) == payload


@pytest.mark.parametrize("fn, bits, n", [(unpack_10bit, 10, 4), (unpack_12bit, 12, 2)])
def test_wrong_payload_size_gives_expected_and_actual(fn, bits, n):
    need = 8 * 4 * bits // 8
    with pytest.raises(ValueError, match=rf"x\.RAW: payload is {need - 1} bytes but a 8×4 frame packed at "
                                         rf"{bits} bits needs {need} bytes"):
        fn(b"\0" * (need - 1), width=8, height=4, what="x.RAW")


def test_pack_rejects_out_of_range_values():
    with pytest.raises(ValueError, match="outside the 10-bit range 0…1023"):
        pack_10bit(np.full((2, 4), 1024, np.uint16))
    with pytest.raises(ValueError, match="not a multiple of 4"):
        pack_10bit(np.zeros((3, 3), np.uint16))


@pytest.mark.parametrize("upper_left, pattern", [("gr", "GRBG"), ("r", "RGGB"), ("b", "BGGR"), ("gb", "GBRG")])
def test_bayer_pattern_from_tile_and_upper_left(upper_left, pattern):
    got, sites = bayer_pattern("r,gr:gb,b", upper_left)
    assert got == pattern and sites[0][0] == upper_left
    assert sorted(c for row in sites for c in row) == ["b", "gb", "gr", "r"]
    assert bayer_pattern("monochrome", "gr")[0] == "mono"
    with pytest.raises(ValueError, match="upperLeftPixel 'x' is not in the tile"):
        bayer_pattern("r,gr:gb,b", "x")


def test_raw_format_of_the_real_white_image_txt():
    doc = json.loads(shared_data(*WHITE_TXT).read_text())
    fmt = raw_format(doc)
    assert (fmt.width, fmt.height, fmt.bits, fmt.endianness) == (7728, 5368, 10, "little")
    assert fmt.pattern == "GRBG" and fmt.payload_bytes == 51_854_880
    assert fmt.black == dict.fromkeys(("r", "gr", "gb", "b"), 64.0)
    assert fmt.white == dict.fromkeys(("r", "gr", "gb", "b"), 1023.0)
    assert fmt.ccm[0][0] == pytest.approx(2.4827811717987061)
    assert fmt.to_attrs()["black"] == [[64.0, 64.0], [64.0, 64.0]]


def test_raw_format_of_illum_picture_metadata_per_site():
    md = illum_picture_metadata(raw=IllumRawFormat(black={"r": 60, "gr": 61, "gb": 62, "b": 63}),
                                settings=IllumPictureSettings(white_balance={"r": 1.5, "gr": 1.0, "gb": 1.0, "b": 1.2}))
    fmt = raw_format(md)
    attrs = fmt.to_attrs()
    assert attrs["bayer_pattern"] == "GRBG"
    assert attrs["black"] == [[61.0, 60.0], [63.0, 62.0]]          # gr r / b gb
    assert attrs["white_balance"] == [[1.0, 1.5], [1.2, 1.0]]
    assert attrs["exposure_bias"] == pytest.approx(0.2689966559410095)


def test_f01_style_metadata_gives_bggr():
    md = {"image": {"width": 3280, "height": 3280, "rawDetails": {
        "pixelFormat": {"black": {"r": 168, "gr": 168, "gb": 168, "b": 168}, "white": 4095},
        "pixelPacking": {"endianness": "big", "bitsPerPixel": 12},
        "mosaic": {"tile": "r,gr:gb,b", "upperLeftPixel": "b"}}}}
    fmt = raw_format(md)
    assert fmt.pattern == "BGGR" and fmt.bits == 12 and fmt.payload_bytes == 16_137_600
    assert fmt.white["gb"] == 4095.0


@pytest.mark.parametrize("drop, path", [
    (("image", "pixelFormat", "black"), "'image.pixelFormat.black' or 'image.rawDetails.pixelFormat.black'"),
    (("image", "mosaic"), "'image.mosaic' or 'image.rawDetails.mosaic' or 'devices.sensor.mosaic'"),
    (("image", "pixelPacking"), "'image.pixelPacking.bitsPerPixel'"),
])
def test_missing_required_key_names_the_key_path(drop, path):
    md = copy.deepcopy(illum_picture_metadata())
    node = md
    for key in drop[:-1]:
        node = node[key]
    del node[drop[-1]]
    if drop[-1] == "mosaic":
        del md["devices"]["sensor"]["mosaic"]
    if drop[-1] == "pixelPacking":
        del md["devices"]["sensor"]["bitsPerPixel"]
    with pytest.raises(ValueError, match="capture.LFR: missing required key " + path.replace(".", r"\.")):
        raw_format(md, what="capture.LFR")


def test_missing_channel_in_levels():
    md = illum_picture_metadata()
    del md["image"]["pixelFormat"]["white"]["gb"]
    with pytest.raises(ValueError, match=r"image\.pixelFormat\.white: missing required key\(s\) gb"):
        raw_format(md)
