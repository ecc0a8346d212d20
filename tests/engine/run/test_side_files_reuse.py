"""Side files are verified on reuse like stores: a node whose ``{node}.files`` lost a file, or
holds one whose bytes or size changed, is recomputed (one line on stderr naming the file),
never reported reused; untouched, it is reused with nothing computed.

A real small run through the CLI: the synthetic-scene reader → focal-stack → export-png (one
PNG per focal-stack plane). The truth is outside the code under test: the planes' α as this
test states them (the files' names), the bytes of the first run (a copy kept by the test), the
PNG decoder (OpenCV) and the file sizes the stage recorded in its own store.
"""

import json
import shutil

import cv2
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")

ALPHAS = [-0.5, 0.0, 0.5]
CATALOG = """\
captures:
  scene:
    driver: synthetic-scene
    args: {seed: 3, views: 5, size: [24, 32],
           objects: [{name: near, alpha: 0.5, rect: [4, 20, 4, 28]}]}
"""
PIPELINE = f"""\
catalog: catalog.yaml
workdir: work
stages:
  stack: {{plugin: focal-stack, inputs: {{lf: source}}, params: {{alpha: {ALPHAS}}}}}
  png: {{plugin: export-png, inputs: {{images: stack}}}}
"""


def _run(proj, capsys):
    code = main(["run", str(proj / "pipeline.yaml"), "--no-progress", "--json"])
    out = capsys.readouterr()
    assert code == 0, out.out + out.err
    doc = json.loads(out.out)
    status = {(cap, node): n["status"] for cap, entry in doc["captures"].items() for node, n in entry["nodes"].items()}
    return status, out.err


def _pngs(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


@pytest.fixture
def project(tmp_path, capsys):
    """The project after its first run, with a copy of the PNGs that run wrote."""
    (tmp_path / "catalog.yaml").write_text(CATALOG)
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    status, _ = _run(tmp_path, capsys)
    assert set(status.values()) == {"computed"}
    folder = tmp_path / "work" / "scene" / "png.files"
    first = _pngs(folder)
    assert len(first) == len(ALPHAS), sorted(first)  # one PNG per plane, as this test asked
    recorded = xr.open_zarr(tmp_path / "work" / "scene" / "png.zarr")
    assert dict(zip(recorded["file"].values, recorded["file_bytes"].values)) == {n: len(b) for n, b in first.items()}
    return {"proj": tmp_path, "folder": folder, "first": first}


def test_untouched_side_files_are_reused_nothing_computed(project, capsys):
    status, err = _run(project["proj"], capsys)
    assert set(status.values()) == {"reused"}
    assert "recomputing" not in err
    assert _pngs(project["folder"]) == project["first"]


def test_a_deleted_side_file_recomputes_its_node_and_comes_back_identical(project, capsys):
    name = sorted(project["first"])[1]
    (project["folder"] / name).unlink()
    status, err = _run(project["proj"], capsys)
    assert status[("scene", "png")] == "computed"
    assert status[("scene", "stack")] == status[("scene", "source")] == "reused"
    assert f"recomputing png of scene: png.files/{name} missing" in err
    assert err.count("recomputing") == 1
    assert _pngs(project["folder"]) == project["first"], "every file back, byte for byte"
    again, err = _run(project["proj"], capsys)
    assert set(again.values()) == {"reused"} and "recomputing" not in err


@pytest.mark.parametrize("damage", ["same size, bytes changed", "truncated", "replaced by a folder"])
def test_a_changed_side_file_recomputes_its_node(project, capsys, damage):
    name = sorted(project["first"])[0]
    path = project["folder"] / name
    data = bytearray(path.read_bytes())
    if damage == "same size, bytes changed":
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
        why = "changed (checksum mismatch"
    elif damage == "truncated":
        path.write_bytes(bytes(data[:100]))
        why = f"changed (size 100 bytes, {len(data):,} recorded)"
    else:
        path.unlink()
        path.mkdir()
        why = "changed (no longer a regular file)"
    status, err = _run(project["proj"], capsys)
    assert status[("scene", "png")] == "computed"
    assert f"recomputing png of scene: png.files/{name} {why}" in err
    assert _pngs(project["folder"]) == project["first"]
    for png in project["folder"].glob("*.png"):
        assert cv2.imread(str(png)) is not None, png


def test_a_marker_of_an_older_lfgraph_recomputes_once_then_is_reused(project, capsys):
    marker = project["folder"] / MARKER
    doc = json.loads(marker.read_text())
    assert sorted(doc["files"]) == sorted(project["first"])  # each file with [size, crc32c]
    assert all(entry[0] == len(project["first"][n]) for n, entry in doc["files"].items())
    doc["files"] = sorted(doc["files"])  # what an older lfgraph wrote: names only
    marker.write_text(json.dumps(doc))
    status, err = _run(project["proj"], capsys)
    assert status[("scene", "png")] == "computed"
    assert "recomputing png of scene: png.files/ recorded by an older lfgraph without checksums" in err
    assert _pngs(project["folder"]) == project["first"]
    again, err = _run(project["proj"], capsys)
    assert set(again.values()) == {"reused"} and "recomputing" not in err
def test_a_whole_side_file_folder_deleted_recomputes_its_node(project, capsys):
    shutil.rmtree(project["folder"])
    status, err = _run(project["proj"], capsys)
    assert status[("scene", "png")] == "computed"
    assert "recomputing png of scene: png.files/ missing" in err
    assert _pngs(project["folder"]) == project["first"]
