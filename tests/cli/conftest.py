"""Shared fixtures of the command-line tests: a small synthetic Illum capture, its white image in a
caldata tar (the camera's layout), and one ``lfgraph decode`` of it through the CLI."""

import json
import tarfile

import pytest

from lfgraph.cli import main

from capture_facts import FOCUS, OTHER_ALPHAS, SERIAL, SIZE, ZOOM, add_member, retag


@pytest.fixture(scope="session")
def capture(tmp_path_factory):
    """The synthetic camera's LFR + white image, and a caldata tar in the camera's layout holding the
    right white image among decoys (other zoom, other focus: black frames that would ruin a decode)."""
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytroParams, resolve_camera

    root = tmp_path_factory.mktemp("decode")
    params = SyntheticLytroParams(size=SIZE)
    paths = write_synthetic_capture(root / "cam", resolve_camera(params), params.scene, ideal_lf=False)
    white_raw, white_txt = paths["white_raw"].read_bytes(), paths["white_txt"].read_bytes()
    black = bytes(len(white_raw))
    tar_path = root / f"caldata-{SERIAL}.tar"
    with tarfile.open(tar_path, "w") as tar:
        manifest = {"calibrationFiles": [{"name": f"MOD_000{i}.GCT", "hash": "0" * 40} for i in range(3)]}
        add_member(tar, "unitdata/cal_file_manifest.json", json.dumps(manifest).encode())
        add_member(tar, "unitdata/MOD_0000.RAW", black)
        add_member(tar, "unitdata/MOD_0000.TXT", retag(white_txt, zoom=ZOOM + 400))
        add_member(tar, "unitdata/MOD_0001.RAW", white_raw)
        add_member(tar, "unitdata/MOD_0001.TXT", white_txt)
        add_member(tar, "unitdata/MOD_0002.RAW", black)
        add_member(tar, "unitdata/MOD_0002.TXT", retag(white_txt, focus=FOCUS + 250))
    truth = json.loads(paths["ground_truth"].read_text())
    return {"lfr": paths["lfr"], "white_dir": paths["white_images"], "tar": tar_path, "truth": truth,
            "root": root, "white_txt": white_txt, "white_raw": white_raw}


@pytest.fixture(scope="session")
def decoded(capture):
    """One decode through the CLI: views, refocus at each object's α and two others, GIFs, ROIs, depth map."""
    objects = capture["truth"]["objects"]
    alphas = [round(o["alpha"], 4) + 0.0 for o in objects.values()] + list(OTHER_ALPHAS)  # + 0.0: no "-0"
    rois = capture["root"] / "rois.yaml"
    rois.write_text("".join(f"{name}: {o['roi']}\n" for name, o in objects.items()))
    out = capture["root"] / "out"
    argv = ["decode", str(capture["lfr"]), "--white", str(capture["tar"]), "--out", str(out), "--gif",
            "--refocus=" + ",".join(f"{a:g}" for a in alphas), "--rois", str(rois), "--depth", "--no-progress"]
    code = main(argv)
    return {"code": code, "out": out, "alphas": alphas, "argv": argv}


