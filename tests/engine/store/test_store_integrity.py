"""Stores are verified before they are trusted: chunk checksums, manifest, codec allow-list.

The truth is outside the code under test: a bit flipped by the test in a chunk file, a zarr v2
store with a pickled coordinate written byte by byte here, and the values written by the test.
"""

import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.run.execute import run_plan
from lfgraph.run.node import execute_node
from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, NodeResult
from lfgraph.store.integrity import CorruptStore, UnsafeStore, check_metadata, check_store
from lfgraph.model import ATTR_FINGERPRINT
from lfgraph.store.ownership import NotOwned
from lfgraph.store.stores import is_complete, read_attrs, write_store


def _run(proj, registry, **kw):
    plan = compile_pipeline(proj / "pipeline.yaml", registry, captures=["cap-a"])
    return {r.node: r for r in run_plan(plan, progress=False, **kw)}


def _flip_a_bit(chunk):
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0x10
    chunk.write_bytes(bytes(data))


def _store(tmp_path):
    path = tmp_path / "cap" / "node.zarr"
    values = np.arange(2 * 64, dtype=np.float32).reshape(2, 64)
    write_store(xr.Dataset({"a": (("u", "y"), values)}), path, provenance={ATTR_FINGERPRINT: "f"})
    return path, values


def test_a_flipped_bit_is_found_by_inspect_verify_naming_store_and_chunk(tmp_path, capsys):
    path, _ = _store(tmp_path)
    assert main(["inspect", "--verify", str(path)]) == 0
    assert "chunks of 1 arrays with matching crc32c checksums" in capsys.readouterr().out
    _flip_a_bit(path / "a" / "c" / "1" / "0")
    assert main(["inspect", "--verify", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}: array 'a' chunk c/1/0: checksum mismatch" in err, err


def test_a_node_reading_a_corrupt_input_fails_naming_store_and_chunk(toy_project, registry):
    _run(toy_project, registry)
    plan = compile_pipeline(toy_project / "pipeline.yaml", registry, captures=["cap-a"])
    scaled = toy_project / "work" / "cap-a" / "scaled.zarr"
    chunk = sorted(p for p in (scaled / "lf" / "c").rglob("*") if p.is_file())[4]
    _flip_a_bit(chunk)  # after its producer finished: the reader's checksums must catch it
    upstream = [NodeResult("cap-a", n, COMPUTED, 0.0, "") for n in ("scaled", "source")]
    result = execute_node(plan.tasks[("cap-a", "mean")], True, False, None, *upstream)
    assert result.status == FAILED
    where = chunk.relative_to(scaled / "lf").as_posix()
    assert f"CorruptStore: {scaled}: array 'lf' chunk {where}: checksum mismatch" in result.error, result.error


@pytest.mark.parametrize("damage", ["chunk deleted", "chunk added", "metadata edited"])
def test_a_store_changed_after_completion_is_not_complete(tmp_path, damage):
    path, _ = _store(tmp_path)
    if damage == "chunk deleted":  # zarr would silently read the fill value
        (path / "a" / "c" / "1" / "0").unlink()
        expected = "a/c/1/0 is missing"
    elif damage == "chunk added":
        (path / "a" / "c" / "2").mkdir()
        (path / "a" / "c" / "2" / "0").write_bytes(b"\0" * 8)
        expected = "a file lfgraph did not write inside the store"
    else:
        meta = path / "a" / "zarr.json"
        meta.write_text(meta.read_text().replace('"NaN"', '"Infinity"'))
        expected = "a/zarr.json: .*(size|metadata changed)"
    assert not is_complete(path)
    with pytest.raises(CorruptStore, match=expected):
        check_store(path)


def test_a_corrupt_store_is_recomputed_and_its_dependent_gets_the_true_values(toy_project, registry):
    assert {r.status for r in _run(toy_project, registry).values()} == {COMPUTED}
    cap = toy_project / "work" / "cap-a"
    _flip_a_bit(next(p for p in sorted((cap / "scaled.zarr" / "lf" / "c").rglob("*")) if p.is_file()))
    # the dependent is recomputed too (its input list changes), reading the scaled store
    pipeline = toy_project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text().replace("inputs: {lf: scaled, other: source}", "inputs: {lf: scaled}"))
    s = _run(toy_project, registry)
    assert s["source"].status == REUSED
    assert s["scaled"].status == COMPUTED, "a store failing verification is never reused"
    assert "its store failed verification" in s["scaled"].detail and "checksum mismatch" in s["scaled"].detail
    source = xr.open_zarr(cap / "source.zarr")["lf"].values
    truth = (source * np.float32(3.0)).mean(axis=(0, 1))  # the pipeline's factor 3, mean over u, v
    np.testing.assert_allclose(xr.open_zarr(cap / "mean.zarr")["image"].values, truth, rtol=1e-6)
    check_store(cap / "scaled.zarr", chunks=True)


class _Payload:
    """Unpickling this creates a file: proof that code from the store ran."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _pickle_v2_store(path, attrs, proof):
    """A zarr v2 store (written here byte by byte) whose ``roi`` coordinate is pickled."""
    import numcodecs

    path.mkdir(parents=True)
    roi = {"zarr_format": 2, "shape": [1], "chunks": [1], "dtype": "|O", "compressor": None,
           "filters": [{"id": "pickle", "protocol": 5}], "fill_value": 0, "order": "C",
           "dimension_separator": "."}
    meta = {".zgroup": {"zarr_format": 2}, ".zattrs": attrs, "roi/.zarray": roi,
            "roi/.zattrs": {"_ARRAY_DIMENSIONS": ["roi"]}}
    for key, doc in meta.items():
        (path / key).parent.mkdir(exist_ok=True)
        (path / key).write_text(json.dumps(doc))
    (path / ".zmetadata").write_text(json.dumps({"zarr_consolidated_format": 1, "metadata": meta}))
    (path / "roi" / "0").write_bytes(numcodecs.Pickle().encode(np.array([_Payload(str(proof))], dtype=object)))
    assert b"open" in (path / "roi" / "0").read_bytes() and pickle  # the payload is really in there


def test_a_pickled_v2_store_with_lfgraph_attrs_is_never_decoded_nor_reused(toy_project, registry, tmp_path):
    _run(toy_project, registry)
    store = toy_project / "work" / "cap-a" / "mean.zarr"
    attrs = read_attrs(store)
    import shutil

    shutil.rmtree(store)
    proof = tmp_path / "code-ran"
    _pickle_v2_store(store, attrs, proof)
    env = {**os.environ, "NUMCODECS_ALLOW_UNSAFE_PICKLE_DECODE": "1"}
    out = subprocess.run([sys.executable, "-m", "lfgraph", "inspect", str(store)], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out
    assert f"{store}: array 'roi' uses codec 'pickle', which lfgraph never decodes" in out.stderr, out.stderr
    assert not is_complete(store, attrs[ATTR_FINGERPRINT])
    with pytest.raises(NotOwned, match=r"mean\.zarr: a folder without lfgraph's marker .*a zarr store"):
        _run(toy_project, registry)
    assert not proof.exists(), "code from the store was executed"


def test_a_v3_store_asking_for_a_codec_outside_the_allow_list_is_refused(tmp_path, capsys):
    path, _ = _store(tmp_path)
    meta = path / "a" / "zarr.json"
    doc = json.loads(meta.read_text())
    doc["codecs"].insert(1, {"name": "numcodecs.pickle", "configuration": {}})
    meta.write_text(json.dumps(doc))
    with pytest.raises(UnsafeStore, match=r"array 'a' uses codec 'numcodecs.pickle'"):
        check_metadata(path)
    assert main(["inspect", str(path)]) == 1
    assert "array 'a' uses codec 'numcodecs.pickle', which lfgraph never decodes" in capsys.readouterr().err
