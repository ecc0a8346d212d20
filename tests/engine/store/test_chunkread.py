"""The one-pass input reader returns exactly what was written, stays lazy, and names a bad chunk.

Truth: arrays written by the test (independent of the reader), and a bit flipped by the test.
"""

import numpy as np
import pytest
import xarray as xr

from lfgraph.store.chunkread import VerifiedChunks
from lfgraph.store.integrity import CorruptStore
from lfgraph.store.stores import open_input, write_store


@pytest.fixture(params=["blosc", "raw"])
def layout(request, monkeypatch):
    """Both codec pipelines lfgraph writes: small floats get Blosc; with the threshold at 0 every
    float array is stored uncompressed (``bytes → crc32c``), as large light fields are."""
    import lfgraph.store.stores

    if request.param == "raw":
        monkeypatch.setattr(lfgraph.store.stores, "RAW_FLOAT_BYTES", 0)
    return request.param


def _codecs(path, name):
    import json

    return [c["name"] for c in json.loads((path / name / "zarr.json").read_text())["codecs"]]


def _write(tmp_path):
    rng = np.random.default_rng(3)
    lf = rng.random((3, 4, 5, 7, 3)).astype(np.float32)
    lf[0, 1, 2] = np.nan
    counts = rng.integers(-9, 9, 11).astype(np.int16)
    ds = xr.Dataset({"lf": (("u", "v", "y", "x", "channel"), lf), "counts": (("k",), counts),
                     "big": (("r", "s"), rng.random((9, 10)))})
    path = tmp_path / "cap" / "node.zarr"
    write_store(ds, path, provenance={})
    return path, lf, counts, ds["big"].values


def test_every_variable_reads_back_bit_exact_through_the_one_pass_reader(tmp_path, layout):
    path, lf, counts, big = _write(tmp_path)
    assert _codecs(path, "lf") == (["bytes", "crc32c"] if layout == "raw" else ["bytes", "blosc", "crc32c"])
    assert _codecs(path, "counts") == ["bytes", "blosc", "crc32c"]  # integers: always Blosc
    ds = open_input(path)
    assert isinstance(ds["lf"].variable._data.array, VerifiedChunks)
    np.testing.assert_array_equal(ds["lf"].values, lf)  # NaN included
    assert ds["counts"].dtype == np.int16
    np.testing.assert_array_equal(ds["counts"].values, counts)
    np.testing.assert_array_equal(ds["big"].values, big)
    np.testing.assert_array_equal(ds["lf"].isel(u=1, v=slice(1, 4, 2), x=slice(None, None, -2)).values,
                                  lf[1, 1:4:2, :, ::-2])
    np.testing.assert_array_equal(ds["lf"][2, 3, 1:4, 6].values, lf[2, 3, 1:4, 6])
    np.testing.assert_array_equal(ds["big"].isel(r=[0, 5, 2]).values, big[[0, 5, 2]])


def test_a_corrupt_chunk_fails_only_the_read_that_touches_it_naming_store_and_chunk(tmp_path, layout):
    path, lf, _, _ = _write(tmp_path)
    chunk = path / "lf" / "c" / "2" / "1" / "0" / "0" / "0"
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0x04
    chunk.write_bytes(bytes(data))
    ds = open_input(path)
    np.testing.assert_array_equal(ds["lf"].isel(u=0).values, lf[0])  # lazy: other views still read
    with pytest.raises(CorruptStore, match=rf"{path}: array 'lf' chunk c/2/1/0/0/0: checksum mismatch"):
        ds["lf"].values
    with pytest.raises(CorruptStore, match=rf"{path}: array 'lf' chunk c/2/1/0/0/0: checksum mismatch"):
        ds["lf"].isel(u=2, v=1, x=slice(1, 3)).values  # a part of the chunk: the whole is checked


def test_many_readers_at_once_each_get_their_own_values(tmp_path, layout):
    """Chunks are read by a thread pool into per-thread buffers: concurrent reads of different
    views (as dask's threads do) must not see each other's bytes."""
    from concurrent.futures import ThreadPoolExecutor

    path, lf, _, _ = _write(tmp_path)
    ds = open_input(path)
    wanted = [(u, v) for u in range(3) for v in range(4)] * 3
    with ThreadPoolExecutor(6) as pool:
        got = list(pool.map(lambda uv: ds["lf"].isel(u=uv[0], v=slice(uv[1], None)).values, wanted))
    for (u, v), values in zip(wanted, got):
        np.testing.assert_array_equal(values, lf[u, v:])


def test_the_store_listing_is_every_file_with_its_size(tmp_path):
    """list_files (one scandir per folder) against os.walk + lstat: files, nested folders, a
    symlink to a folder (listed, not followed), the root marker left out."""
    import os

    from lfgraph.store.integrity import MARKER, list_files

    root = tmp_path / "s"
    (root / "a" / "b").mkdir(parents=True)
    (root / "a" / "b" / "c").write_bytes(b"12345")
    (root / "x.json").write_text("{}")
    (root / MARKER).write_text("{}")
    (root / "a" / MARKER).write_text("{} ")  # not the root marker: listed
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "big").write_bytes(b"0" * 100)
    os.symlink(tmp_path / "elsewhere", root / "a" / "link")
    expected = {}
    for folder, dirs, files in os.walk(root):
        for name in files + [d for d in dirs if os.path.islink(os.path.join(folder, d))]:
            rel = os.path.relpath(os.path.join(folder, name), root).replace(os.sep, "/")
            if rel != MARKER:
                expected[rel] = os.lstat(os.path.join(folder, name)).st_size
    assert list_files(root) == expected
    assert set(expected) == {"a/b/c", "x.json", f"a/{MARKER}", "a/link"}


def test_chunks_lfgraph_writes_itself_are_what_zarr_reads(tmp_path, layout):
    """Uncompressed arrays are written chunk by chunk by lfgraph.store.chunkwrite: zarr's own reader
    (its crc32c codec checking each chunk) must read the very values, NaN and edge included."""
    path, lf, counts, big = _write(tmp_path)
    plain = xr.open_zarr(path, chunks=None, consolidated=True)
    np.testing.assert_array_equal(plain["lf"].values, lf)
    np.testing.assert_array_equal(plain["big"].values, big)
    np.testing.assert_array_equal(plain["counts"].values, counts)
    assert sorted(p.name for p in (path / "lf" / "c" / "2").iterdir()) == ["0", "1", "2", "3"]


def test_the_chunk_writer_pads_an_edge_chunk_as_zarr_does(tmp_path):
    import zarr
    from zarr.codecs import Crc32cCodec

    from lfgraph.store.chunkwrite import write_raw_chunks

    values = np.arange(5 * 7, dtype=np.float32).reshape(5, 7)
    ours = zarr.create_array(str(tmp_path / "ours"), shape=(5, 7), chunks=(2, 3), dtype="float32",
                             compressors=(Crc32cCodec(),), fill_value=np.nan, zarr_format=3)
    write_raw_chunks(tmp_path, "ours", values)
    np.testing.assert_array_equal(ours[...], values)
    theirs = zarr.create_array(str(tmp_path / "theirs"), shape=(5, 7), chunks=(2, 3), dtype="float32",
                               compressors=(Crc32cCodec(),), fill_value=np.nan, zarr_format=3)
    theirs[...] = values
    for f in sorted((tmp_path / "theirs" / "c").rglob("*")):
        if f.is_file():
            mine = tmp_path / "ours" / f.relative_to(tmp_path / "theirs")
            assert mine.read_bytes() == f.read_bytes(), f  # byte for byte what zarr writes


def test_large_floats_are_compressed_only_where_it_pays(tmp_path):
    """≥ 1 MiB float arrays: noise (a light field's grain) is stored uncompressed, a weight map
    of ones with Blosc; both read back exactly, through lfgraph's reader and zarr's."""
    rng = np.random.default_rng(5)
    lf = (0.5 + rng.normal(0, 0.004, (5, 5, 64, 64, 3))).astype(np.float32)  # 1.2 MB
    weight = np.ones((5, 5, 64, 64, 3), dtype=np.float32)
    weight[:, :, :4] = 0.25
    ds = xr.Dataset({"lf": (("u", "v", "y", "x", "channel"), lf),
                     "weight": (("u", "v", "y", "x", "channel"), weight)})
    path = tmp_path / "cap" / "node.zarr"
    write_store(ds, path, provenance={})
    assert _codecs(path, "lf") == ["bytes", "crc32c"]
    assert _codecs(path, "weight") == ["bytes", "blosc", "crc32c"]
    assert sum(f.stat().st_size for f in (path / "weight").rglob("*") if f.is_file()) < weight.nbytes / 20
    for opened in (open_input(path), xr.open_zarr(path, chunks=None)):
        np.testing.assert_array_equal(opened["lf"].values, lf)
        np.testing.assert_array_equal(opened["weight"].values, weight)


def test_a_scalar_reads_back_through_the_one_pass_reader(tmp_path, layout):
    """0-d variables (a calibration's RMS, a FOV's yaw step) are read into the output, not into a copy."""
    ds = xr.Dataset({"rms": ((), 0.0812), "step": ((), np.float32(11.62)), "n": ((), np.int64(7)),
                     "per": (("pose",), [0.1, 0.2])})
    path = tmp_path / "cap" / "scalars.zarr"
    write_store(ds, path, provenance={})
    got = open_input(path)
    assert float(got["rms"]) == 0.0812 and float(got["step"]) == np.float32(11.62) and int(got["n"]) == 7
    assert got["per"].values.tolist() == [0.1, 0.2]
