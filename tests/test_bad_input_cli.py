"""Bad input through the real CLI: one clear message naming file and cause, non-zero exit,
nothing marked complete, earlier complete stores untouched."""

import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from lfgraph.cli import main
from lfgraph.store.stores import is_complete, read_attrs


def _write_views(folder: Path, n: int = 3, size=(12, 16)) -> None:
    folder.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for r in range(1, n + 1):
        for c in range(1, n + 1):
            cv2.imwrite(str(folder / f"view_{r}_{c}.png"), (rng.random((*size, 3)) * 255).astype(np.uint8))


@pytest.fixture
def project(tmp_path):
    _write_views(tmp_path / "good")
    _write_views(tmp_path / "bad")
    (tmp_path / "catalog.yaml").write_text(
        "captures:\n"
        "  good:\n    driver: view-folder\n"
        "    args: {path: '{{ CATALOG_DIR }}/good', pattern: 'view_{row}_{col}.png', views: [3, 3]}\n"
        "  bad:\n    driver: view-folder\n"
        "    args: {path: '{{ CATALOG_DIR }}/bad', pattern: 'view_{row}_{col}.png', views: [3, 3]}\n")
    (tmp_path / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  stack:\n    plugin: focal-stack\n    inputs: {lf: source}\n    params: {alpha: [-0.5, 0, 0.5]}\n")
    return tmp_path


def _run(project, capsys, *extra):
    code = main(["run", str(project / "pipeline.yaml"), "--no-progress", *extra])
    out = capsys.readouterr()
    return code, out.out + out.err


def _break(project, how: str) -> str:
    bad = project / "bad"
    victim = bad / "view_2_3.png"
    if how == "missing file":
        victim.unlink()
        return r"view_2_3.png"
    if how == "corrupt image":
        victim.write_bytes(victim.read_bytes()[:40])
        return r"view_2_3.png.*(corrupt|truncated|decode)"
    if how == "wrong number of views":
        for c in (1, 2, 3):
            shutil.copy(bad / f"view_3_{c}.png", bad / f"view_4_{c}.png")
        return r"(4|12).*views|views.*(4|12)"
    if how == "missing folder":
        shutil.rmtree(bad)
        return r"bad.*(not found|does not exist|no such)"
    raise AssertionError(how)


@pytest.mark.parametrize("how", ["missing file", "corrupt image", "wrong number of views", "missing folder"])
def test_bad_capture_fails_alone_with_a_clear_message(project, capsys, how):
    code, _ = _run(project, capsys)
    assert code == 0
    good_stack = project / "work" / "good" / "stack.zarr"
    bad_source = project / "work" / "bad" / "source.zarr"
    before = read_attrs(good_stack)
    pattern = _break(project, how)
    code, text = _run(project, capsys, "--force")
    assert code == 1
    failed = [line for line in text.splitlines() if line.startswith("FAILED bad/source")]
    assert len(failed) == 1, text
    assert re.search(pattern, failed[0], flags=re.I), failed[0]
    # the bad capture's old stores were not replaced by anything incomplete; the good one is redone
    assert is_complete(bad_source)  # the earlier complete store is untouched by the failure
    assert read_attrs(bad_source)["lfgraph:fingerprint"]
    assert is_complete(good_stack) and read_attrs(good_stack)["lfgraph:fingerprint"] == before["lfgraph:fingerprint"]
    assert not list((project / "work").glob("*/.*tmp*"))


def test_nan_light_field_is_refused(tmp_path):
    from lfgraph.model import make_light_field
    from lfgraph.plugins.stage import StageContext
    from lfgraph_plugins.refocus.stage import FocalStack, FocalStackParams

    lf = np.random.default_rng(0).random((3, 3, 8, 8, 3)).astype(np.float32)
    lf[1, 1, 2, 2, 0] = np.nan
    with pytest.raises(ValueError, match="1 NaN/inf light-field samples"):
        FocalStack().run({"lf": make_light_field(lf)}, FocalStackParams(), StageContext("c", "stack"))


def test_roi_outside_the_image_fails_that_node_only(project, capsys):
    (project / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  search:\n    plugin: alpha-search\n    inputs: {lf: source}\n"
        "    params: {alpha: [-0.5, 0, 0.5], rois: {inside: [0, 8, 0, 8], edge: [4, 20, 0, 8]}}\n")
    code, text = _run(project, capsys)
    assert code == 1
    assert ("FAILED good/search: ValueError: alpha-search on capture 'good', input 'lf': "
            "ROI 'edge' = [4, 20, 0, 8] is outside the 12×16 image") in text
    assert is_complete(project / "work" / "good" / "source.zarr")
    assert not is_complete(project / "work" / "good" / "search.zarr")


@pytest.mark.parametrize("damage", ["truncated", "wrong magic", "sha1 mismatch"])
def test_damaged_lfr_capture_fails_with_its_cause(tmp_path, capsys, damage):
    from lfgraph_plugins.lytro.container import write_lfr
    from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata
    from lfgraph_plugins.lytro.illum_models import IllumRawFormat

    rng = np.random.default_rng(0)
    mosaic = rng.integers(64, 1023, size=(16, 24), dtype=np.uint16)
    lfr = tmp_path / "capture.LFR"
    write_lfr(lfr, metadata=illum_picture_metadata(raw=IllumRawFormat(width=24, height=16)), raw=mosaic)
    data = bytearray(lfr.read_bytes())
    if damage == "truncated":
        data = data[: len(data) // 2]
        expected = r"capture\.LFR.*truncated"
    elif damage == "wrong magic":
        data[1:4] = b"XYZ"
        expected = r"capture\.LFR: not a Lytro LFP/LFR container: starts with 89 58 59 5a"
    else:
        i = data.index(b"sha1-") + 200  # a byte inside the first section's payload
        data[i] ^= 0xFF
        expected = r"capture\.LFR.*sha1"
    lfr.write_bytes(bytes(data))
    (tmp_path / "catalog.yaml").write_text(
        "captures:\n  cap:\n    driver: lytro-lfr\n    args: {path: '{{ CATALOG_DIR }}/capture.LFR'}\n")
    (tmp_path / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  decode:\n    plugin: lenslet-decode\n    inputs: {raw: source}\n")
    code = main(["run", str(tmp_path / "pipeline.yaml"), "--no-progress"])
    text = capsys.readouterr().out
    assert code == 1
    line = next(l for l in text.splitlines() if l.startswith("FAILED cap/source"))
    assert re.search(expected, line, flags=re.I), line
    assert not is_complete(tmp_path / "work" / "cap" / "source.zarr")
    assert not is_complete(tmp_path / "work" / "cap" / "decode.zarr")
