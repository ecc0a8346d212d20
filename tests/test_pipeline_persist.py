"""``pipelines/full-capture.yaml`` as shipped (decode and vignetting ``persist: false``) against
the same pipeline with every node stored, on a small crop of the same synthetic Illum camera.

The two runs share one workdir: the persisted run first, then its stores of the intermediate and
the downstream nodes are deleted and the shipped pipeline runs, reusing only the source. The
results downstream of the in-memory nodes must be the persisted run's, bit for bit; the
in-memory nodes leave no store; and a rerun computes nothing.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from lfgraph.cli import main

ROOT = Path(__file__).resolve().parents[1]
PIPELINE = ROOT / "pipelines" / "full-capture.yaml"
CAPTURE = "synthetic-illum-full"  # the shipped pipeline's source, here a 60×90-lenslet crop
IN_MEMORY = ("decode", "vignetting")
STORED = ("corrected", "search", "biqa")


def _pipeline(tmp: Path, *, persist_all: bool) -> Path:
    doc = yaml.safe_load(PIPELINE.read_text())
    assert all(doc["stages"][n].get("persist") is False for n in IN_MEMORY)  # as shipped
    doc["catalog"] = str(tmp / "catalog.yaml")
    if persist_all:
        for node in IN_MEMORY:
            del doc["stages"][node]["persist"]
    path = tmp / ("persisted.yaml" if persist_all else "full-capture.yaml")
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _run(pipeline: Path, workdir: Path, capsys) -> str:
    code = main(["run", str(pipeline), "--workdir", str(workdir), "--no-progress"])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


def _values(workdir: Path) -> dict:
    out = {}
    for node in STORED:
        ds = xr.open_zarr(workdir / CAPTURE / f"{node}.zarr", chunks=None)
        out[node] = {name: ds[name].values for name in ds.variables}
    return out


def test_full_capture_in_memory_matches_the_persisted_run(tmp_path, capsys):
    (tmp_path / "catalog.yaml").write_text(
        f"captures:\n  {CAPTURE}: {{driver: synthetic-lytro, args: {{size: [60, 90], seed: 0}}}}\n")
    work = tmp_path / "work"
    _run(_pipeline(tmp_path, persist_all=True), work, capsys)
    persisted = _values(work)
    for node in IN_MEMORY + STORED:
        shutil.rmtree(work / CAPTURE / f"{node}.zarr")

    out = _run(_pipeline(tmp_path, persist_all=False), work, capsys)
    assert "5 computed, 1 reused" in out, out  # the source reused, the rest through memory
    assert f"{CAPTURE}/decode: decoded 15×15 views" in out  # the in-memory node's own summary line
    for node in IN_MEMORY:
        assert not (work / CAPTURE / f"{node}.zarr").exists()
    in_memory = _values(work)
    for node in STORED:
        assert in_memory[node].keys() == persisted[node].keys()
        for name, values in persisted[node].items():
            np.testing.assert_array_equal(in_memory[node][name], values, err_msg=f"{node}.{name}")
    alpha = xr.open_zarr(work / CAPTURE / "search.zarr")["alpha_refined"].values
    assert np.all(np.isfinite(alpha)) and alpha.size == 3  # lion, rhino, bear

    again = _run(_pipeline(tmp_path, persist_all=False), work, capsys)
    assert "0 computed, 6 reused" in again, again  # the corrected store is up to date: nothing recomputed


@pytest.mark.parametrize("value", ["'no'", "0", "[false]"])
def test_a_bad_persist_value_in_the_shipped_pipeline(tmp_path, capsys, value):
    text = PIPELINE.read_text().replace("catalog: ../data-catalog.yaml", f"catalog: {ROOT / 'data-catalog.yaml'}")
    lines = text.splitlines()
    row = next(i for i, line in enumerate(lines) if line.strip() == "persist: false")
    lines[row] = lines[row].replace("false", value)
    bad = tmp_path / "full-capture.yaml"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"full-capture.yaml:{row + 1}:5 stages.decode.persist: Input should be a valid boolean" in err, err
