"""``lfgraph inspect WORKDIR [--pipeline]`` and ``lfgraph inspect STORE --png`` on a workdir written
by a real ``lfgraph run``: the synthetic scene, its focal stack, α map and α search.

Truths from outside the scan: which node the test changed or deleted (and the pipeline's own
wiring for its dependents), and for the thumbnails the scene generator's arrays
(:func:`lfgraph_plugins.synthetic_scene.scene.make_scene`) converted to 8 bits by the
documented rule (clip to [0, 1], ×255, rounded).
"""

from __future__ import annotations

import json
import shutil
import textwrap

import numpy as np
import pytest
from PIL import Image

from lfgraph.cli import main

OBJECTS = [{"name": "near", "alpha": 0.8, "rect": [6, 30, 4, 28]}, {"name": "far", "alpha": -0.6, "rect": [10, 40, 36, 60]}]
SCENE = {"seed": 3, "views": 5, "size": [48, 64], "objects": OBJECTS}
STACK_ALPHA = {"start": -1.0, "stop": 1.0, "step": 0.5}  # holds α = 0 exactly
NODES = ["source", "inner", "stack", "depth", "search"]


def _pipeline(root, *, seed=SCENE["seed"], stack_step=STACK_ALPHA["step"], name="pipeline.yaml"):
    (root / f"catalog-{seed}.yaml").write_text(textwrap.dedent(f"""
        captures:
          scene:
            driver: synthetic-scene
            args: {json.dumps({**SCENE, "seed": seed})}
    """))
    (root / name).write_text(textwrap.dedent(f"""
        catalog: catalog-{seed}.yaml
        workdir: work
        stages:
          stack:
            plugin: focal-stack
            inputs: {{lf: source}}
            params: {{alpha: {json.dumps({**STACK_ALPHA, "step": stack_step})}}}
          depth:
            plugin: depth-map
            inputs: {{lf: source, stack: stack}}
            params: {{png: false}}
          inner:
            plugin: select-views
            inputs: {{lf: source}}
            params: {{drop_border: 1}}
            persist: false
          search:
            plugin: alpha-search
            inputs: {{lf: inner}}
            params: {{alpha: {{start: -2.0, stop: 2.0, step: 0.25}}}}
    """))
    return root / name


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    root = tmp_path_factory.mktemp("inspect-run")
    assert main(["run", str(_pipeline(root)), "--no-progress"]) == 0
    return root


@pytest.fixture
def project(ran, tmp_path):
    """A private copy of the run's folder (pipeline, catalog, workdir) a test may damage."""
    root = tmp_path / "p"
    shutil.copytree(ran, root)
    return root


def _table(out: str) -> dict[str, tuple[str, str]]:
    """node → (state, rest of the line) of the scene capture's rows."""
    rows = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0] == "scene" and parts[1] in NODES:
            state = "not persisted" if parts[2:4] == ["not", "persisted"] else parts[2]
            rows[parts[1]] = (state, line)
    return rows


def _inspect(capsys, *args):
    code = main(["inspect", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_every_node_of_a_fresh_run_is_complete(ran, capsys):
    code, out, err = _inspect(capsys, ran / "work", "--pipeline", ran / "pipeline.yaml")
    assert code == 0, err
    rows = _table(out)
    assert {n: s for n, (s, _) in rows.items()} == {"source": "complete", "stack": "complete", "depth": "complete",
                                                    "search": "complete", "inner": "not persisted"}
    size = sum(f.stat().st_size for f in (ran / "work" / "scene" / "stack.zarr").rglob("*") if f.is_file())
    assert f"{size / 1e3:.1f} kB" in rows["stack"][1] or f"{size / 1e6:.1f} MB" in rows["stack"][1]
    assert "4 complete, 1 not persisted" in out


def test_without_a_pipeline_the_workdir_tells_complete_and_says_staleness_needs_one(ran, capsys):
    code, out, err = _inspect(capsys, ran / "work")
    assert code == 0, err
    assert {n: s for n, (s, _) in _table(out).items()} == {n: "complete" for n in ("source", "stack", "depth", "search")}
    assert "--pipeline" in out and "staleness" in out


@pytest.mark.parametrize("change, stale", [
    ({"stack_step": 0.25}, {"stack", "depth"}),  # a param: that node and its dependents
    ({"seed": SCENE["seed"] + 1}, {"source", "stack", "depth", "search"}),  # the capture: every stored node
], ids=["param", "capture"])
def test_a_change_makes_the_stored_nodes_it_reaches_stale(project, capsys, change, stale):
    changed = _pipeline(project, **change, name="changed.yaml")
    code, out, err = _inspect(capsys, project / "work", "--pipeline", changed)
    assert code == 0, err
    states = {n: s for n, (s, _) in _table(out).items()}
    stored = {n: "stale" if n in stale else "complete" for n in ("source", "stack", "depth", "search")}
    assert states == {**stored, "inner": "not persisted"}


def test_a_deleted_store_is_missing_and_a_corrupt_marker_incomplete(project, capsys):
    shutil.rmtree(project / "work" / "scene" / "search.zarr")
    marker = project / "work" / "scene" / "stack.zarr" / ".lfgraph-owner.json"
    marker.write_text(marker.read_text()[:-7])
    code, out, err = _inspect(capsys, project / "work", "--pipeline", project / "pipeline.yaml")
    assert code == 0, err
    states = {n: s for n, (s, _) in _table(out).items()}
    assert states == {"source": "complete", "stack": "incomplete", "depth": "complete", "search": "missing",
                      "inner": "not persisted"}
    code, out, err = _inspect(capsys, project / "work")
    assert {n: s for n, (s, _) in _table(out).items()} == {"source": "complete", "stack": "incomplete",
                                                          "depth": "complete"}


def test_a_node_that_failed_in_the_last_run_is_named_with_its_error(project, capsys):
    shutil.rmtree(project / "work" / "scene" / "depth.zarr")
    bad = project / "pipeline.yaml"
    bad.write_text(bad.read_text().replace("params: {png: false}", "params: {png: false, cost_window: 4000}"))
    assert main(["run", str(bad), "--no-progress"]) == 1
    capsys.readouterr()
    code, out, err = _inspect(capsys, project / "work", "--pipeline", bad)
    assert code == 0, err
    rows = _table(out)
    assert rows["depth"][0] == "failed" and "failed in the last run" in rows["depth"][1]
    assert rows["stack"][0] == "complete" and rows["search"][0] == "complete"


def test_a_folder_lfgraph_did_not_write_is_refused(tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    code, out, err = _inspect(capsys, tmp_path / "mine")
    assert code == 1 and out == ""
    assert f"{tmp_path / 'mine'}" in err and "not a workdir lfgraph wrote" in err and ".lfgraph-owner.json" in err


def _rgb8(image):
    return np.round(np.clip(np.asarray(image, np.float32), 0, 1) * 255).astype(np.uint8)


def _scene_lf():
    from lfgraph_plugins.synthetic_scene.scene import make_scene

    views = (SCENE["views"], SCENE["views"])
    scene = make_scene(objects=OBJECTS, seed=SCENE["seed"], views=views, size=tuple(SCENE["size"]))
    return np.asarray(scene["lf"].values)


def test_png_of_the_light_field_is_the_scenes_centre_view(ran, tmp_path, capsys):
    out = tmp_path / "lf.png"
    code, _, err = _inspect(capsys, ran / "work" / "scene" / "source.zarr", "--png", out)
    assert code == 0, err
    lf = _scene_lf()
    c = SCENE["views"] // 2
    np.testing.assert_array_equal(np.asarray(Image.open(out).convert("RGB")), _rgb8(lf[c, c]))


def test_png_of_the_focal_stack_is_its_alpha_zero_slice(ran, tmp_path, capsys):
    out = tmp_path / "stack.png"
    code, _, err = _inspect(capsys, ran / "work" / "scene" / "stack.zarr", "--png", out)
    assert code == 0, err
    truth = _rgb8(_scene_lf().mean(axis=(0, 1)))  # α = 0: no shift, the mean of the views
    got = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert got.shape == truth.shape
    assert np.abs(got - truth).max() <= 1 and np.mean(got == truth) > 0.99


def test_png_of_the_alpha_map_is_coloured(ran, tmp_path, capsys):
    out = tmp_path / "depth.png"
    code, _, err = _inspect(capsys, ran / "work" / "scene" / "depth.zarr", "--png", out)
    assert code == 0, err
    got = np.asarray(Image.open(out).convert("RGB"))
    assert got.shape == (SCENE["size"][0], SCENE["size"][1], 3)
    # viridis runs dark blue → yellow as α grows: the nearer object (larger α) is the brighter one
    near, far = got[10:26, 8:24].astype(float), got[14:36, 40:56].astype(float)
    assert OBJECTS[0]["alpha"] > OBJECTS[1]["alpha"]
    assert near[..., :2].sum(-1).mean() > far[..., :2].sum(-1).mean() + 100


def test_png_of_a_store_no_plugin_draws_names_its_variables(ran, tmp_path, capsys):
    out = tmp_path / "search.png"
    code, _, err = _inspect(capsys, ran / "work" / "scene" / "search.zarr", "--png", out)
    assert code == 1 and not out.exists()
    assert "no installed plugin draws a thumbnail" in err and "alpha" in err


def test_a_flipped_chunk_byte_is_corrupt_as_a_run_would_find_it(project, capsys):
    chunk = next(p for p in sorted((project / "work" / "scene" / "stack.zarr" / "focal_stack").rglob("*"))
                 if p.is_file() and p.name != "zarr.json")
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0xFF
    chunk.write_bytes(bytes(data))
    code, out, err = _inspect(capsys, project / "work", "--pipeline", project / "pipeline.yaml")
    assert code == 0, err
    state, line = _table(out)["stack"]
    assert state == "corrupt" and "stack.zarr" in line


def test_store_flags_on_a_workdir_are_refused(ran, tmp_path, capsys):
    code, out, err = _inspect(capsys, ran / "work", "--png", tmp_path / "w.png")
    assert code == 2 and "--png applies to one store" in err and not (tmp_path / "w.png").exists()
