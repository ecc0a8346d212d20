"""A decode without a white image must not write garbage views (issue 17, item 1).

``lfgraph decode CAP.LFR --out OUT`` estimates the lenslet grid from the scene itself. Unseeded,
that estimate locks onto the scene's texture (the demo crop: 8.9 px at 30° with a 21.6 px RMS
residual). The capture's metadata give the pitch and rotation, so the estimate is seeded with them
and checked against them; without metadata the fit itself is judged. The truth is the synthetic
camera's own parameters (``ground_truth.json``: ``lens_pitch_m / pixel_pitch_m`` and
``mla_rotation``), never the stage's output.
"""

from __future__ import annotations

import json
import math

import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph.cli import main
from lfgraph.model import ATTR_GRID
from lfgraph.store.stores import is_complete


def _write(root, size):
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytroParams, resolve_camera

    params = SyntheticLytroParams(size=size)
    paths = write_synthetic_capture(root / "cam", resolve_camera(params), params.scene, ideal_lf=False)
    camera = json.loads(paths["ground_truth"].read_text())["camera"]
    return {"lfr": paths["lfr"], "root": root, "camera": camera}


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """The demo's synthetic Illum capture (the 120 × 170-lenslet crop of data-catalog.yaml's
    synthetic-illum), decoded without its white image: there the unseeded estimate locks onto the scene."""
    return _write(tmp_path_factory.mktemp("nowhite"), (120, 170))


def _grid_attrs(store):
    value = xr.open_zarr(store).attrs[ATTR_GRID]
    return json.loads(value) if isinstance(value, str) else dict(value)


def test_decode_without_white_uses_the_metadata_grid(capture, capsys):
    """No --white: the grid is the camera's (pitch within 0.1 %, rotation within 0.05°), views written."""
    out = capture["root"] / "out-ok"
    code = main(["decode", str(capture["lfr"]), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err  # before: pitch 8.9 px at 30°, 21.6 px residual, 225 garbage views
    cam = capture["camera"]
    grid = _grid_attrs(out / "capture" / "grid.zarr")
    true_pitch = cam["lens_pitch_m"] / cam["pixel_pitch_m"]
    assert grid["source"] == "raw"
    assert abs(grid["pitch_x"] / true_pitch - 1) < 1e-3, (grid["pitch_x"], true_pitch)
    assert abs(math.degrees(grid["rotation"] - cam["mla_rotation"])) < 0.05
    assert grid["residual_rms"] < 0.1 * true_pitch
    assert len(list((out / "capture" / "views.files").glob("view_*.png"))) == 15 * 15


def _retag_pitch(src, dst, factor):
    """Copy an LFR with devices.mla.lensPitch scaled (valid sha1s: a consistent, wrong metadata)."""
    from lfgraph_plugins.lytro.container import read_container, sha1_ref, write_container

    c = read_container(src)
    md = dict(c.metadata)
    md["devices"] = {**md["devices"], "mla": {**md["devices"]["mla"],
                                              "lensPitch": md["devices"]["mla"]["lensPitch"] * factor}}
    mdb, pmb = json.dumps(md).encode(), json.dumps(c.private_metadata).encode()
    frame = {"metadataRef": sha1_ref(mdb), "privateMetadataRef": sha1_ref(pmb), "imageRef": sha1_ref(c.raw_payload)}
    write_container(dst, {"frames": [{"frame": frame}]}, [mdb, pmb, c.raw_payload])


def test_estimate_disagreeing_with_metadata_is_refused(capture, capsys):
    """Metadata saying 0.7 × the true pitch: refused naming the file, both pitches; no views, grid not complete."""
    lfr = capture["root"] / "wrong-pitch.LFR"
    _retag_pitch(capture["lfr"], lfr, 0.7)
    out = capture["root"] / "out-wrong"
    code = main(["decode", str(lfr), "--out", str(out), "--no-progress"])
    printed = capsys.readouterr()
    text = printed.out + printed.err
    assert code != 0
    stated = 0.7 * capture["camera"]["lens_pitch_m"] / capture["camera"]["pixel_pitch_m"]
    assert str(lfr) in text and "metadata say pitch" in text and f"{stated:.2f} px" in text, text
    assert "no white image" in text and "--white" in text
    assert not (out / "wrong-pitch" / "views.files").exists()
    assert not is_complete(out / "wrong-pitch" / "grid.zarr")
    assert not is_complete(out / "wrong-pitch" / "decode.zarr")


def test_bad_fit_without_metadata_is_refused(capture):
    """No lenslet hint (a camera without metadata): the scene-locked fit (residual ≫ pitch) is refused."""
    from lfgraph_plugins.lenslet.stage import LensletGrid
    from lfgraph_plugins.lytro.capture import load_lfr

    ds = load_lfr(capture["lfr"])
    ds.attrs.pop("lenslet_hint")
    stage = LensletGrid()
    ctx = StageContext(capture="cap", node="grid", artifact_dir=capture["root"] / "nohint")
    with pytest.raises(ValueError, match=r"RMS residual of [\d.]+ px \(\d+% of the pitch; at most 25% is a "
                                         r"lenslet grid\)") as err:
        stage.run({"raw": ds}, stage.Params(), ctx)
    assert str(capture["lfr"]) in str(err.value) and "scene itself" in str(err.value)
    assert not (capture["root"] / "nohint" / "grid_overlay.png").exists()


def test_rotation_disagreement_is_refused():
    """The kernel: a 30° estimate against a ~0° metadata rotation names both angles and the key."""
    from types import SimpleNamespace

    from lfgraph_plugins.lenslet.judge import GridEvidenceError, judge_grid

    est = SimpleNamespace(model=SimpleNamespace(pitch_x=14.3, rotation=math.radians(30.0), kind="hex"),
                          residual_rms=0.2)
    with pytest.raises(GridEvidenceError, match=r"cap.LFR: .*rotation 30.00°.*metadata say rotation -0.03° "
                                                r"\(devices.mla.rotation; tolerance 1°\)"):
        judge_grid(est, {"pitch": 14.29, "rotation": -0.00055}, what="cap.LFR", source="raw")
    # a hex lattice turned by 60° is the same lattice: accepted
    est60 = SimpleNamespace(model=SimpleNamespace(pitch_x=14.3, rotation=math.radians(59.99), kind="hex"),
                            residual_rms=0.2)
    judge_grid(est60, {"pitch": 14.29, "rotation": 0.0}, what="cap.LFR", source="raw")
