"""Hostile but well-formed input files: one located error of the project's type, nothing allocated
from a size a file claims."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from lfgraph.cli import main
from lfgraph.errors import InputError
from lfgraph_plugins.lytro.capture import load_lfr
from lfgraph_plugins.lytro.container import read_container
from lfgraph_plugins.lytro.errors import LytroFormatError
from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata
from lfgraph_plugins.lytro.illum_models import IllumRawFormat
from lfgraph_plugins.lytro.sections import sha1_ref, write_container
from lfgraph_plugins.readers.hci4d import find_hci_files
from lfgraph_plugins.readers.pattern import scan_view_grid

MD = illum_picture_metadata(raw=IllumRawFormat(width=8, height=4))


def _lfr(path: Path, meta: bytes) -> Path:
    raw = bytes(8 * 4 * 5 // 4)
    toc = {"frames": [{"frame": {"metadataRef": sha1_ref(meta), "imageRef": sha1_ref(raw)}}]}
    write_container(path, toc, [meta, raw], toc_index=2)  # valid container, valid SHA-1s
    return path


def _with(key: str, value) -> bytes:
    md = copy.deepcopy(MD)
    node = md
    for k in key.split(".")[:-1]:
        node = node[k]
    node[key.split(".")[-1]] = value
    return json.dumps(md).encode()


@pytest.mark.parametrize("meta, expected", [
    (b"[" * 10000 + b"]" * 10000, r"section sha1-[0-9a-f]{40} \(section 0, payload at byte offset 112\): "
                                  r"JSON nested too deep to parse \(expected at most 64 levels\)"),
    (b"[" * 200 + b"]" * 200, r"JSON nested more than 64 deep at \[0\]"),
    (_with("image.width", None), r"raw image metadata: image\.width is None, expected a whole number 1…65536"),
    (_with("image.width", "wide"), r"image\.width is 'wide', expected a whole number 1…65536"),
    (_with("image.pixelFormat.black", "x"),
     r"image\.pixelFormat\.black is 'x', expected a number or a per-channel mapping \{r, gr, gb, b\}"),
    (_with("image.pixelFormat.black", {"r": "x", "gr": 1, "gb": 1, "b": 1}),
     r"image\.pixelFormat\.black\.r is 'x', expected a finite number"),
    (b"[1, 2, 3]", r"the frame metadata is a JSON list, expected a JSON object"),
    (_with("image.color.ccm", [[1, 2], [3]]), r"image\.color\.ccm is a JSON list, expected a list of 9 numbers"),
    (_with("devices.mla.lensPitch", "x"), r"metadata: devices\.mla\.lensPitch is 'x', expected a finite number"),
    (_with("image.pixelPacking.bitsPerPixel", 11), r"bitsPerPixel is 11, expected 10, 12 or 16 bits per pixel"),
])
def test_hostile_lfr_metadata_gives_one_located_error(tmp_path, meta, expected):
    path = _lfr(tmp_path / "hostile.LFR", meta)
    with pytest.raises(LytroFormatError, match=expected) as err:
        load_lfr(path)
    assert str(err.value).startswith(str(path)) and isinstance(err.value, InputError)


def test_a_100_gib_sparse_lfr_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "huge.LFR"
    with open(path, "wb") as f:
        f.truncate(100 * 1024**3)  # sparse: no disk used
    with pytest.raises(LytroFormatError, match=r"huge\.LFR: file is 100\.0 GiB, larger than any Lytro "
                                               r"capture \(at most 2 GiB read\)"):
        read_container(path)


def _hci_project(tmp_path: Path, cfg: str) -> Path:
    scene = tmp_path / "scene"
    scene.mkdir()
    for i in range(4):
        cv2.imwrite(str(scene / f"input_Cam{i:03d}.png"), np.full((6, 7, 3), 40 * i, np.uint8))
    (scene / "parameters.cfg").write_text(cfg)
    (tmp_path / "catalog.yaml").write_text("captures:\n  scene:\n    driver: hci4d\n    args: {path: scene}\n")
    (tmp_path / "pipeline.yaml").write_text("catalog: catalog.yaml\nworkdir: work\nstages:\n  views:\n"
                                            "    plugin: select-views\n    inputs: {lf: source}\n")
    return scene


def test_a_billion_hci_cameras_are_refused_before_anything_is_allocated(tmp_path, capsys):
    scene = _hci_project(tmp_path, "[extrinsics]\nnum_cams_x = 1000000000\nnum_cams_y = 1\n")
    with pytest.raises(InputError, match=r"parameters\.cfg: \[extrinsics\] num_cams_x = 1000000000: "
                                         r"expected a whole number 1…256"):
        find_hci_files(scene)
    assert main(["validate", str(tmp_path / "pipeline.yaml")]) == 0  # validate: a warning, no allocation
    err = capsys.readouterr().err
    assert "warning: scene/source will fail: InputError:" in err and "num_cams_x = 1000000000" in err


def test_a_grid_larger_than_the_views_present_is_refused(tmp_path):
    scene = _hci_project(tmp_path, "[extrinsics]\nnum_cams_x = 200\nnum_cams_y = 200\n")
    with pytest.raises(InputError, match=r"num_cams_y × num_cams_x = 200×200 = 40000 views, but the "
                                         r"folder holds 4 input_CamNNN\.png \(at most 4096 views\)"):
        find_hci_files(scene)


def test_a_view_name_with_a_huge_index_is_refused_before_listing_the_grid(tmp_path):
    for name in ("v_1_1.png", "v_1_999999999.png"):
        (tmp_path / name).write_bytes(b"")
    with pytest.raises(InputError, match=r"asks for a 1×999999999 grid = 999999999 views .* but matches 2 files"):
        scan_view_grid(tmp_path, "v_{row}_{col}.png")
    (tmp_path / "v_1_999999999.png").unlink()
    with pytest.raises(InputError, match=r"asks for a 100000×100000 grid = 10000000000 views"):
        scan_view_grid(tmp_path, "v_{row}_{col}.png", views=(100000, 100000))
