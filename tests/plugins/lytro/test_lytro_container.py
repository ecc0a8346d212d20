"""Lytro LFP / LFR containers: real F01 files, write → read round trips, malformed files."""

from __future__ import annotations

import hashlib
import json
import random
import struct

import cv2
import numpy as np
import pytest

from lfgraph.testing import shared_data
from lfgraph_plugins.lytro.container import (LytroFormatError, read_container, sha1_ref, write_container,
                                             write_lfr)
from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata, illum_private_metadata
from lfgraph_plugins.lytro.illum_models import IllumRawFormat
from lfgraph_plugins.lytro.bitpack import pack_10bit, unpack_10bit

LFP = "lytro_lfp_containers_python-lfp-reader"


def small_illum(h=24, w=40, seed=0):
    rng = np.random.default_rng(seed)
    mosaic = rng.integers(0, 1024, (h, w), dtype=np.uint16)
    return mosaic, illum_picture_metadata(raw=IllumRawFormat(width=w, height=h)), illum_private_metadata(serial="SYN123")


# --------------------------------------------------------------------------- real files

@pytest.mark.parametrize("name, n_sections, content", [
    ("IMG_0001-stk.lfp", 14, {"jpeg": 12, "binary": 1}),
    ("IMG_0002-stk.lfp", 4, {"h264": 2, "binary": 1}),
    ("IMG_0002-dm.lfp", 3, {"binary": 2}),
])
def test_real_f01_processed_files_parse_and_verify(name, n_sections, content):
    path = shared_data(LFP, name)
    c = read_container(path)
    assert len(c.sections) == n_sections
    assert [s.kind for s in c.sections].count("LFM") == 1
    data = path.read_bytes()
    for s in c.sections:  # independent check of every sha1 and of the layout
        assert data[s.offset:s.offset + 4] in (b"\x89LFM", b"\x89LFC")
        assert struct.unpack(">I", data[s.offset + 12:s.offset + 16])[0] == s.length
        assert "sha1-" + hashlib.sha1(data[s.payload_offset:s.payload_offset + s.length]).hexdigest() == s.sha1
    assert c.frame_path == "picture.frameArray[0].frame"
    counts: dict[str, int] = {}
    for s in c.image_sections():
        counts[s["content"]] = counts.get(s["content"], 0) + 1
    assert counts == content
    # every content section is named by the TOC and listed as unused (this reader doesn't decode it)
    assert {s["sha1"] for s in c.unused_sections} == {s.sha1 for s in c.sections if s.kind == "LFC"}
    assert all(s["paths"] for s in c.unused_sections)
    # processed pictures: the frame's raw / metadata sections are not in the file
    assert not c.has_raw and c.raw_payload is None and c.metadata is None
    assert set(c.missing_refs) == {f"picture.frameArray[0].frame.{k}"
                                   for k in ("metadataRef", "privateMetadataRef", "imageRef")}
    with pytest.raises(LytroFormatError, match=r"no raw frame: .*imageRef sha1-06ae4.* not among its"):
        c.require_raw()


def test_real_refocus_stack_jpegs_match_the_toc():
    c = read_container(shared_data(LFP, "IMG_0001-stk.lfp"))
    stack = c.toc["picture"]["accelerationArray"][0]
    assert stack["type"] == "com.lytro.acceleration.refocusStack" and c.accelerations() == [stack["type"]]
    images = stack["vendorContent"]["imageArray"]
    assert len(images) == 12
    for entry in images:
        jpeg = cv2.imdecode(np.frombuffer(c.payload(entry["imageRef"]), np.uint8), cv2.IMREAD_COLOR)
        assert jpeg.shape[:2] == (entry["height"], entry["width"]) == (1080, 1080)
    lut = stack["vendorContent"]["depthLut"]
    assert len(c.payload(lut["imageRef"])) == lut["width"] * lut["height"] * 4  # float32 depth LUT
    with pytest.raises(LytroFormatError, match="refocusStack: a processed picture"):
        c.require_raw()


def test_real_depth_map_sections():
    c = read_container(shared_data(LFP, "IMG_0002-dm.lfp"))
    vc = c.toc["picture"]["accelerationArray"][0]["vendorContent"]
    for key in ("depthMap", "confidenceMap"):
        payload = c.payload(vc[key]["imageRef"])
        depth = np.frombuffer(payload, "<f4").reshape(vc["height"], vc["width"])
        assert np.all(np.isfinite(depth))
    d = np.frombuffer(c.payload(vc["depthMap"]["imageRef"]), "<f4")
    assert vc["minLambda"] - 1 <= d.min() and d.max() <= vc["maxLambda"] + 1


# --------------------------------------------------------------------------- round trips

def test_write_lfr_round_trip_exact(tmp_path):
    mosaic, md, pm = small_illum()
    toc = write_lfr(tmp_path / "a.LFR", metadata=md, raw=mosaic, private_metadata=pm,
                    extra_sections=[("hotPixelRef", b"\x01\x02\x03")])
    c = read_container(tmp_path / "a.LFR")
    assert c.frame_path == "frames[0].frame" and c.has_raw
    assert c.metadata == md and c.private_metadata == pm and c.toc == toc
    assert np.array_equal(unpack_10bit(c.raw_payload, width=40, height=24), mosaic)
    assert c.raw_payload == pack_10bit(mosaic)
    # Illum layout: 11 LFC sections, then the LFM
    assert [s.kind for s in c.sections] == ["LFC"] * 11 + ["LFM"]
    assert c.payload(toc["frames"][0]["frame"]["hotPixelRef"]) == b"\x01\x02\x03"
    paths = {p for s in c.unused_sections for p in s["paths"]}
    assert "frames[0].frame.hotPixelRef" in paths and "thumbnails[0].imageRef" in paths
    assert not c.missing_refs


def test_sections_in_shuffled_order_still_resolve(tmp_path):
    mosaic, md, pm = small_illum(seed=3)
    raw = pack_10bit(mosaic)
    jpeg = cv2.imencode(".jpg", np.zeros((8, 8), np.uint8))[1].tobytes()
    named = {"metadataRef": md, "privateMetadataRef": pm, "imageRef": raw}
    enc = {k: v if isinstance(v, bytes) else json.dumps(v).encode() for k, v in named.items()}
    toc = {"frames": [{"frame": {k: sha1_ref(v) for k, v in enc.items()}}],
           "thumbnails": [{"imageRef": sha1_ref(jpeg)}]}
    payloads = list(enc.values()) + [jpeg, b"not referenced"]
    rng = random.Random(7)
    for trial in range(4):
        rng.shuffle(payloads)
        path = tmp_path / f"s{trial}.lfr"
        write_container(path, toc, payloads, toc_index=rng.randrange(len(payloads) + 1))
        c = read_container(path)
        assert c.metadata == md and c.private_metadata == pm
        assert np.array_equal(unpack_10bit(c.require_raw(), width=40, height=24), mosaic)
        unref = [s for s in c.unused_sections if not s["paths"]]
        assert len(unref) == 1 and c.payload(unref[0]["sha1"]) == b"not referenced"


def test_f01_layout_toc_first(tmp_path):
    from lfgraph_plugins.lytro.bitpack import pack_12bit, unpack_12bit

    img = np.random.default_rng(1).integers(0, 4096, (6, 8), dtype=np.uint16)
    md, raw = {"image": {"width": 8, "height": 6}}, pack_12bit(img)
    toc = {"picture": {"frameArray": [{"frame": {"metadataRef": sha1_ref(json.dumps(md).encode()),
                                                 "imageRef": sha1_ref(raw)}}]}}
    write_container(tmp_path / "f.lfp", toc, [json.dumps(md).encode(), raw])
    c = read_container(tmp_path / "f.lfp")
    assert c.sections[0].kind == "LFM" and c.frame_path == "picture.frameArray[0].frame"
    assert c.metadata == md and np.array_equal(unpack_12bit(c.require_raw(), width=8, height=6), img)
    assert set(c.missing_refs) == set()


def test_imageio_reads_our_lfr_layout(tmp_path):
    imageio = pytest.importorskip("imageio")
    mosaic, md, pm = small_illum()
    write_lfr(tmp_path / "a.lfr", metadata=md, raw=mosaic, private_metadata=pm)
    reader = imageio.get_reader(tmp_path / "a.lfr", format="lytro-lfr", meta_only=True)
    meta = reader.get_meta_data()
    assert meta["metadata"] == md and meta["privateMetadata"] == pm
    assert meta["thumbnail"]["image"].shape[:2] == (24, 40)


def test_imageio_decodes_a_full_size_illum_lfr_like_ours(tmp_path):
    imageio = pytest.importorskip("imageio")
    rng = np.random.default_rng(5)
    mosaic = rng.integers(0, 1024, (5368, 7728), dtype=np.uint16)
    write_lfr(tmp_path / "full.LFR", metadata=illum_picture_metadata(), raw=mosaic)
    c = read_container(tmp_path / "full.LFR")
    assert len(c.require_raw()) == 51_854_880
    ours = unpack_10bit(c.raw_payload, width=7728, height=5368)
    assert np.array_equal(ours, mosaic)
    theirs = imageio.get_reader(tmp_path / "full.LFR", format="lytro-lfr").get_data(0)
    assert np.array_equal(np.rint(np.asarray(theirs) * 1023).astype(np.uint16), mosaic)


def test_write_lfr_rejects_a_raw_of_the_wrong_size(tmp_path):
    mosaic, md, pm = small_illum()
    with pytest.raises(ValueError, match=r"raw payload is 100 bytes but a 40×24 frame at 10 bits needs 1,200 bytes"):
        write_lfr(tmp_path / "x.LFR", metadata=md, raw=b"\0" * 100)
    with pytest.raises(ValueError, match=r"raw mosaic is 24×41 .* metadata says 24×40"):
        write_lfr(tmp_path / "x.LFR", metadata=md, raw=np.zeros((24, 41), np.uint16))


# --------------------------------------------------------------------------- malformed files

@pytest.fixture
def lfr_bytes(tmp_path):
    mosaic, md, pm = small_illum()
    write_lfr(tmp_path / "ok.LFR", metadata=md, raw=mosaic, private_metadata=pm)
    return read_container(tmp_path / "ok.LFR"), (tmp_path / "ok.LFR").read_bytes()


def test_wrong_magic(tmp_path):
    (tmp_path / "x.lfr").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)
    with pytest.raises(LytroFormatError, match=r"x\.lfr: not a Lytro LFP/LFR container: starts with 89 50 4e 47"):
        read_container(tmp_path / "x.lfr")


def test_wrong_section_magic(tmp_path, lfr_bytes):
    c, data = lfr_bytes
    s = c.sections[2]
    bad = bytearray(data)
    bad[s.offset + 1:s.offset + 4] = b"XYZ"
    (tmp_path / "m.lfr").write_bytes(bytes(bad))
    with pytest.raises(LytroFormatError, match=rf"section 2 at offset {s.offset}: not a section magic"):
        read_container(tmp_path / "m.lfr")


def test_truncated_file_names_section_offset_and_bytes(tmp_path, lfr_bytes):
    c, data = lfr_bytes
    raw = c.section(c.frame["imageRef"])
    cut = raw.payload_offset + 500
    (tmp_path / "t.lfr").write_bytes(data[:cut])
    with pytest.raises(LytroFormatError,
                       match=rf"section {raw.index} at offset {raw.offset} \(LFC sha1-[0-9a-f]+\): truncated "
                             rf"payload: 1,200 bytes expected, 500 available"):
        read_container(tmp_path / "t.lfr")
    (tmp_path / "h.lfr").write_bytes(data[:raw.offset + 40])
    with pytest.raises(LytroFormatError, match=rf"section {raw.index} at offset {raw.offset} \(LFC\): truncated "
                                               r"section header: 96 bytes expected, 40 available"):
        read_container(tmp_path / "h.lfr")
    (tmp_path / "f.lfr").write_bytes(data[:10])
    with pytest.raises(LytroFormatError, match="truncated file header: 16 bytes expected, 10 available"):
        read_container(tmp_path / "f.lfr")


def test_sha1_mismatch_names_section_and_offset(tmp_path, lfr_bytes):
    c, data = lfr_bytes
    meta = c.section(c.frame["metadataRef"])
    bad = bytearray(data)
    bad[meta.payload_offset + 10] ^= 0x01
    (tmp_path / "s.lfr").write_bytes(bytes(bad))
    with pytest.raises(LytroFormatError, match=rf"section {meta.index} at offset {meta.offset} \(LFC\): sha1 "
                                               rf"mismatch: the header names {meta.sha1}"):
        read_container(tmp_path / "s.lfr")


def test_no_toc_and_bad_toc_json(tmp_path):
    write_container(tmp_path / "n.lfr", b"{not json", [b"abc"])
    with pytest.raises(LytroFormatError, match=r"table of contents \(section 0 at offset 16\): not valid JSON"):
        read_container(tmp_path / "n.lfr")
    data = (tmp_path / "n.lfr").read_bytes()
    (tmp_path / "c.lfr").write_bytes(data[:16] + data[16 + 112:])  # drop the LFM (96 + 9 bytes, padded to 112)
    with pytest.raises(LytroFormatError, match="no LFM table of contents among its 1 sections"):
        read_container(tmp_path / "c.lfr")
