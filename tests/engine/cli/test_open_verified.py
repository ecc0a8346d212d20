"""``lfgraph.open(STORE)`` reads as the engine reads an input: marker, manifest, codec allow-list,
chunk checksums. The truth is outside the code: chunks deleted or bit-flipped here, a zarr v2 store
with a pickled payload written byte by byte here, the values written here."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import lfgraph
from lfgraph.store.integrity import CorruptStore, StoreError, UnsafeStore
from lfgraph.model import ATTR_FINGERPRINT, make_light_field
from lfgraph.store.stores import write_store

CHUNK = "lf/c/1/2/0/0/0"  # view u index 1, v index 2


@pytest.fixture
def store(tmp_path):
    path = tmp_path / "cap" / "decode.zarr"
    lf = np.random.default_rng(0).random((3, 3, 8, 10, 3)).astype(np.float32)
    write_store(make_light_field(lf), path, provenance={ATTR_FINGERPRINT: "f"})
    return path, lf


def test_an_intact_store_opens_lazily_chunked_as_written_with_its_values(store):
    path, lf = store
    ds = lfgraph.open(path)
    assert ds["lf"].chunks[:2] == ((1, 1, 1), (1, 1, 1))  # one view per chunk, lazy
    np.testing.assert_array_equal(ds["lf"].values, lf)


def test_a_deleted_chunk_is_an_error_naming_store_and_chunk_not_nan(store):
    path, _ = store
    (path / CHUNK).unlink()
    with pytest.raises(CorruptStore, match=rf"{path}: {CHUNK} is missing"):
        lfgraph.open(path)


def test_a_corrupt_chunk_is_an_error_naming_store_and_chunk(store):
    path, lf = store
    data = bytearray((path / CHUNK).read_bytes())
    data[len(data) // 2] ^= 0x10
    (path / CHUNK).write_bytes(bytes(data))
    ds = lfgraph.open(path)  # same size: found when the chunk is read
    np.testing.assert_array_equal(ds["lf"][0, 0].values, lf[0, 0])  # the other views read
    with pytest.raises(CorruptStore, match=rf"{path}: array 'lf' chunk c/1/2/0/0/0: checksum mismatch"):
        ds["lf"][1, 2].values


def test_a_corrupt_coordinate_chunk_is_an_error_naming_store_and_chunk(store):
    path, _ = store
    data = bytearray((path / "channel" / "c" / "0").read_bytes())  # the labels R, G, B (zarr's own codecs)
    data[len(data) // 2] ^= 0x10
    (path / "channel" / "c" / "0").write_bytes(bytes(data))
    with pytest.raises(CorruptStore, match=rf"{path}: array 'channel' chunk c/0: checksum mismatch"):
        lfgraph.open(path)


def test_a_store_lfgraph_did_not_write_is_refused_naming_it(store):
    path, _ = store
    (path / ".lfgraph-owner.json").unlink()
    with pytest.raises(StoreError, match=rf"{path}: no lfgraph store marker"):
        lfgraph.open(path)


class _Payload:
    """Unpickling this creates a file: proof that code from the store ran."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_zarr_v2_store_with_a_pickle_filter_never_runs_its_payload(tmp_path):
    import numcodecs

    path, proof = tmp_path / "forged.zarr", tmp_path / "code-ran"
    path.mkdir()
    roi = {"zarr_format": 2, "shape": [1], "chunks": [1], "dtype": "|O", "compressor": None,
           "filters": [{"id": "pickle", "protocol": 5}], "fill_value": 0, "order": "C", "dimension_separator": "."}
    meta = {".zgroup": {"zarr_format": 2}, ".zattrs": {}, "roi/.zarray": roi, "roi/.zattrs": {"_ARRAY_DIMENSIONS": ["roi"]}}
    for key, doc in meta.items():
        (path / key).parent.mkdir(exist_ok=True)
        (path / key).write_text(json.dumps(doc))
    (path / ".zmetadata").write_text(json.dumps({"zarr_consolidated_format": 1, "metadata": meta}))
    (path / "roi" / "0").write_bytes(numcodecs.Pickle().encode(np.array([_Payload(str(proof))], dtype=object)))
    probe = f"import lfgraph\ntry:\n    lfgraph.open({str(path)!r})\nexcept Exception as e:\n    print(type(e).__name__, e)\n"
    env = {**os.environ, "NUMCODECS_ALLOW_UNSAFE_PICKLE_DECODE": "1"}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert not proof.exists(), "code from the store was executed"
    assert out.stdout.startswith(f"{UnsafeStore.__name__} {path}: "), out.stdout
    assert "zarr v2" in out.stdout or "pickle" in out.stdout, out.stdout
