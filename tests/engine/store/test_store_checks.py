"""check_store / check_metadata / verify_chunks and the chunk reader's edge cases, called directly
on small stores (no run, no Dask): each damage is done by the test, and each message is checked
against what the test did (the file, its size, the CRC-32C of a published test vector)."""

import json
import os

import numpy as np
import pytest
import xarray as xr

from lfgraph.store import integrity
from lfgraph.store.chunkread import codec_names, fast_variables, fill_value, regular_little_endian
from lfgraph.store.chunkwrite import raw_layout, write_raw_chunks
from lfgraph.store.integrity import CorruptStore, UnsafeStore, check_metadata, check_store
from lfgraph.store.stores import open_input, write_store


def test_crc32c_is_the_castagnoli_checksum():
    # RFC 3720 (iSCSI) B.4 check value of "123456789" for CRC-32C
    assert integrity.crc32c(b"123456789") == 0xE3069283
    assert integrity.crc32c(memoryview(b"x123456789")[1:]) == 0xE3069283


@pytest.fixture
def store(tmp_path):
    rng = np.random.default_rng(1)
    ds = xr.Dataset({"a": (("y", "x"), rng.random((6, 5)).astype(np.float32)),
                     "n": (("k",), np.arange(4, dtype=np.int32))})
    path = tmp_path / "s.zarr"
    write_store(ds, path, provenance={})
    return path


def _marker(path) -> dict:
    return json.loads((path / integrity.MARKER).read_text())


def _set_marker(path, **changes):
    marker = _marker(path)
    marker.update(changes)
    (path / integrity.MARKER).write_text(json.dumps(marker))


def _chunk(path):
    return next(p for p in sorted((path / "a" / "c").rglob("*")) if p.is_file())


def test_an_intact_store_passes_with_its_manifest_of_every_file(store):
    marker = check_store(store, chunks=True)
    assert marker["kind"] == "store" and marker["state"] == "complete"
    files = {p.relative_to(store).as_posix(): p.stat().st_size for p in store.rglob("*")
             if p.is_file() and p.name != integrity.MARKER}
    assert {rel: entry[0] for rel, entry in marker["files"].items()} == files
    for rel, (size, crc) in marker["files"].items():
        is_meta = rel.endswith("zarr.json")
        assert (crc == integrity.crc32c((store / rel).read_bytes())) if is_meta else crc is None
    chunk_files = [rel for rel in files if "/c/" in rel]
    assert integrity.verify_chunks(store, check_metadata(store), marker["files"]) == len(chunk_files) > 0
    assert set(check_metadata(store)) == {"a", "n"}


def test_each_damage_is_named(store, tmp_path):
    chunk = _chunk(store)
    rel = chunk.relative_to(store).as_posix()
    data = bytearray(chunk.read_bytes())
    data[0] ^= 1
    chunk.write_bytes(bytes(data))
    check_store(store)  # sizes and metadata unchanged: only the chunk pass sees it
    stored = int.from_bytes(data[-4:], "little")
    computed = integrity.crc32c(bytes(data[:-4]))
    with pytest.raises(CorruptStore) as err:
        check_store(store, chunks=True)
    assert str(err.value) == (f"{store}: array 'a' chunk {rel[2:]}: checksum mismatch (stored {stored:#010x}, "
                              f"computed {computed:#010x}); the chunk is corrupt")
    chunk.write_bytes(b"ab")
    manifest = _marker(store)["files"]
    manifest[rel][0] = 2
    with pytest.raises(CorruptStore, match=r"array 'a' chunk .*: 2 bytes, too short for a checksum$"):
        integrity.verify_chunks(store, check_metadata(store), manifest)
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store}: {rel}: size 2 bytes, the manifest says {_marker(store)['files'][rel]!r}"
    chunk.unlink()
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store}: {rel} is missing (listed in the manifest)"


def test_added_files_and_changed_metadata_are_named(store):
    (store / "a" / "extra").write_bytes(b"1")
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store / 'a' / 'extra'}: a file lfgraph did not write inside the store"
    (store / "a" / "extra").unlink()
    meta = store / "n" / "zarr.json"
    text = meta.read_text()
    swapped = text.replace('"k"', '"q"')  # same size, other bytes
    assert swapped != text and len(swapped) == len(text)
    meta.write_text(swapped)
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store}: n/zarr.json: metadata changed since lfgraph wrote it (checksum mismatch)"


@pytest.mark.parametrize("change, message", [
    ({"state": "writing"}, "the write of this store was never completed"),
    ({"format": 1}, f"store format 1 of another lfgraph version (this one writes format {integrity.STORE_FORMAT})"),
    ({"files": None}, "the marker has no manifest"),
    ({"kind": "workdir"}, f"no lfgraph store marker ({integrity.MARKER}): not written by lfgraph"),
    ({"written_by": "someone"}, f"no lfgraph store marker ({integrity.MARKER}): not written by lfgraph"),
])
def test_a_marker_that_is_not_a_complete_store_of_this_format_is_named(store, change, message):
    _set_marker(store, **change)
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store}: {message}"


def test_a_bad_entry_a_symlink_or_a_missing_store_is_refused(store, tmp_path):
    marker = _marker(store)
    rel = next(iter(marker["files"]))
    marker["files"][rel] = [marker["files"][rel][0]]  # one field, not [size, crc]
    (store / integrity.MARKER).write_text(json.dumps(marker))
    with pytest.raises(CorruptStore, match="the manifest says"):
        check_store(store)
    link = tmp_path / "link.zarr"
    os.symlink(store, link)
    for path in (link, tmp_path / "nothing.zarr"):
        with pytest.raises(CorruptStore) as err:
            check_store(path)
        assert str(err.value) == f"{path}: not a store folder"
    (store / integrity.MARKER).write_text("[1]")
    assert integrity.read_marker(store) is None
    (store / integrity.MARKER).write_text("{broken")
    assert integrity.read_marker(store) is None


def test_an_array_without_its_checksum_codec_is_named(store):
    meta_path = store / "n" / "zarr.json"
    meta = json.loads(meta_path.read_text())
    meta["codecs"] = [c for c in meta["codecs"] if c["name"] != "crc32c"]
    meta_path.write_text(json.dumps(meta))
    _set_marker(store, files=integrity.store_manifest(store))  # the manifest agrees: only the codec is wrong
    with pytest.raises(CorruptStore) as err:
        check_store(store)
    assert str(err.value) == f"{store}: array 'n' has no crc32c checksum codec"


def _v3(tmp_path, arrays: dict, root_extra=None):
    root = tmp_path / "v3.zarr"
    root.mkdir()
    (root / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group", **(root_extra or {})}))
    for name, meta in arrays.items():
        (root / name).mkdir(parents=True)
        (root / name / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "array", **meta}))
    return root


ALLOWED_CODECS = ", ".join(sorted(integrity.ALLOWED_CODECS))


@pytest.mark.parametrize("meta, message", [
    ({"data_type": "float64", "codecs": [{"name": "bytes"}, {"name": "numcodecs.pickle"}]},
     f"array 'x' uses codec 'numcodecs.pickle', which lfgraph never decodes (allowed: {ALLOWED_CODECS})"),
    ({"data_type": "float64", "codecs": [{"name": "sharding_indexed", "configuration": {
        "codecs": [{"name": "bytes"}], "index_codecs": [{"name": "evil"}]}}]}, "uses codec 'evil'"),
    ({"data_type": "float64", "codecs": [{"name": "sharding_indexed", "configuration": {
        "codecs": [{"name": "zstd"}, {"name": "numcodecs.zlib"}]}}]}, "uses codec 'numcodecs.zlib'"),
    ({"data_type": "float64", "codecs": ["bytes", "lzma"]}, "uses codec 'lzma'"),
    ({"data_type": "float64", "codecs": {"id": "pickle"}}, "uses codec 'pickle'"),
    ({"data_type": {"name": "object"}, "codecs": []},
     f"array 'x' has data type 'object', which lfgraph does not decode (allowed: "
     f"{', '.join(sorted(integrity.ALLOWED_DATA_TYPES))})"),
    ({"data_type": None, "codecs": []}, "has data type 'None'"),
])
def test_v3_metadata_outside_the_allow_list_is_refused_naming_array_and_codec(tmp_path, meta, message):
    root = _v3(tmp_path, {"x": meta})
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value).startswith(f"{root}: ") and message in str(err.value)
    if message.startswith("array"):
        assert str(err.value) == f"{root}: {message}"


def test_consolidated_metadata_is_checked_too(tmp_path):
    bad = {"node_type": "array", "data_type": "float32", "codecs": [{"name": "numcodecs.pickle"}]}
    root = _v3(tmp_path, {}, {"consolidated_metadata": {"metadata": {"hidden": bad}}})
    with pytest.raises(UnsafeStore, match="array 'hidden' uses codec 'numcodecs.pickle'"):
        check_metadata(root)
    (root / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group",
                                                "consolidated_metadata": {"metadata": [1]}}))
    with pytest.raises(CorruptStore) as err:
        check_metadata(root)
    assert str(err.value) == f"{root}: zarr.json: consolidated metadata is not a mapping"


def test_unreadable_or_foreign_metadata_is_named(tmp_path):
    root = _v3(tmp_path, {"g/x": {"data_type": "int8", "codecs": ["bytes", "crc32c"]}})
    assert list(check_metadata(root)) == ["g/x"]
    (root / "g" / "x" / "zarr.json").write_text("[]")
    with pytest.raises(CorruptStore) as err:
        check_metadata(root)
    assert str(err.value) == f"{root}: g/x/zarr.json: metadata is not a JSON object"
    (root / "g" / "x" / "zarr.json").write_text("{nope")
    with pytest.raises(CorruptStore, match=r"^.*: g/x/zarr.json: unreadable metadata \(Expecting"):
        check_metadata(root)
    (root / "zarr.json").write_text(json.dumps({"zarr_format": 2, "node_type": "group"}))
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value) == f"{root}: not a zarr v3 group (zarr.json has no zarr_format 3 group)"
    (root / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "array"}))
    with pytest.raises(UnsafeStore, match="not a zarr v3 group"):
        check_metadata(root)
    (root / "zarr.json").unlink()
    with pytest.raises(CorruptStore) as err:
        check_metadata(root)
    assert str(err.value) == f"{root}: zarr.json is missing"


def _v2(tmp_path, zarray: dict, where="a"):
    root = tmp_path / "v2.zarr"
    (root / where).mkdir(parents=True)
    (root / ".zgroup").write_text(json.dumps({"zarr_format": 2}))
    (root / where / ".zarray").write_text(json.dumps(zarray))
    return root


@pytest.mark.parametrize("zarray, message", [
    ({"dtype": "|O", "compressor": None, "filters": None},
     "array 'a' has object/structured dtype '|O', which lfgraph never decodes (zarr v2 store)"),
    ({"dtype": [["f", "<i4"]], "compressor": None},
     "array 'a' has object/structured dtype [['f', '<i4']], which lfgraph never decodes (zarr v2 store)"),
    ({"dtype": "<f8", "compressor": {"id": "blosc"}, "filters": [{"id": "pickle"}]},
     "array 'a' uses codec 'pickle', which lfgraph never decodes (zarr v2 store)"),
    ({"dtype": "<f8", "compressor": {"id": "zlib"}}, "array 'a' uses codec 'zlib'"),
])
def test_a_v2_store_is_refused_naming_what_it_asks_for(tmp_path, zarray, message):
    root = _v2(tmp_path, zarray)
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value).startswith(f"{root}: {message}")
    if message.endswith("(zarr v2 store)"):
        assert str(err.value) == f"{root}: {message}"


@pytest.mark.parametrize("zmetadata", [{"metadata": [1]}, {"zarr_consolidated_format": 1},
                                       {"metadata": {"b/.zattrs": {"dtype": "|O"}, "b/.zarray": [2]}}])
def test_odd_consolidated_v2_metadata_is_still_refused_as_v2(tmp_path, zmetadata):
    # not a mapping of arrays, no metadata, attributes that happen to hold a "dtype" key: nothing to name
    root = _v2(tmp_path, {"dtype": "<f8", "compressor": None})
    (root / ".zmetadata").write_text(json.dumps(zmetadata))
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value) == (f"{root}: a zarr v2 store; lfgraph writes and reads only zarr v3 stores with "
                              "checksummed chunks")


def test_a_chunk_of_no_array_is_named(store):
    manifest = dict(_marker(store)["files"])
    manifest["stray/c/0"] = [8, None]
    arrays = check_metadata(store)
    with pytest.raises(CorruptStore) as err:
        integrity.verify_chunks(store, arrays, manifest)
    assert str(err.value) == f"{store}: stray/c/0 belongs to no array of the store"


def test_a_plain_v2_store_is_refused_as_v2_and_zmetadata_is_read(tmp_path):
    root = _v2(tmp_path, {"dtype": "<f8", "compressor": {"id": "blosc"}})
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value) == (f"{root}: a zarr v2 store; lfgraph writes and reads only zarr v3 stores with "
                              "checksummed chunks")
    (root / ".zmetadata").write_text(json.dumps({"metadata": {
        "b/.zarray": {"dtype": "|O"}, "b/.zattrs": {}, ".zarray": {"dtype": "<f4", "filters": [{"id": "pickle"}]}}}))
    with pytest.raises(UnsafeStore, match=r"array '(b|\.)' (has object|uses codec 'pickle')"):
        check_metadata(root)
    (root / ".zmetadata").write_text(json.dumps({"metadata": {".zarray": {"dtype": "<f4",
                                                                          "compressor": {"id": "lz"}}}}))
    with pytest.raises(UnsafeStore) as err:
        check_metadata(root)
    assert str(err.value).startswith(f"{root}: array '.' uses codec 'lz'")


def test_one_reader_pool_and_one_reused_buffer_per_thread(tmp_path):
    """The module's promise: one thread pool for all reads (made once per process) and, per thread,
    one compressed-bytes buffer reused from chunk to chunk (a chunk no larger than the buffer gets no
    new allocation); reading emits no warning."""
    import warnings

    from lfgraph.store import chunkread

    assert chunkread._pool() is chunkread._pool()
    big, small = tmp_path / "big", tmp_path / "small"
    big.write_bytes(bytes(range(256)) * 4)
    small.write_bytes(b"0123456789")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        first = chunkread._read_chunk(big)
        buffer = first.obj
        assert bytes(first) == big.read_bytes()
        again = chunkread._read_chunk(big)  # the same size again: the same buffer
        assert again.obj is buffer and bytes(again) == big.read_bytes()
        part = chunkread._read_chunk(small)
        assert part.obj is buffer and bytes(part) == b"0123456789"
    assert chunkread._read_chunk(tmp_path / "absent") is None


def test_the_layout_tests_read_zarr_metadata_as_zarr_writes_it(tmp_path):
    import zarr
    from zarr.codecs import BytesCodec, Crc32cCodec

    def meta(name, **kw):
        zarr.create_array(str(tmp_path / name), shape=(4, 4), chunks=(2, 2), dtype="float32", zarr_format=3, **kw)
        return json.loads((tmp_path / name / "zarr.json").read_text())

    raw = meta("raw", compressors=(Crc32cCodec(),))
    assert codec_names(raw) == ["bytes", "crc32c"] and regular_little_endian(raw) and raw_layout(raw)
    big = meta("big", serializer=BytesCodec(endian="big"), compressors=(Crc32cCodec(),))
    assert not regular_little_endian(big) and not raw_layout(big)
    dots = meta("dots", compressors=(Crc32cCodec(),), chunk_key_encoding={"name": "default", "separator": "."})
    assert not regular_little_endian(dots)
    v2keys = meta("v2keys", compressors=(Crc32cCodec(),), chunk_key_encoding={"name": "v2", "separator": "/"})
    assert not regular_little_endian(v2keys)
    assert codec_names({"codecs": ["bytes", {"name": "crc32c"}]}) == ["bytes", "crc32c"]
    assert codec_names({}) == [] and not regular_little_endian({})
    irregular = dict(raw, chunk_grid={"name": "rectilinear"})
    assert not regular_little_endian(irregular)
    assert regular_little_endian(dict(raw, codecs=["bytes", "crc32c"]))  # no configuration: little by default
    # zarr v3: the default chunk key encoding's separator is "/" when its configuration leaves it out
    assert regular_little_endian(dict(raw, chunk_key_encoding={"name": "default"}))
    assert regular_little_endian(dict(raw, chunk_key_encoding={"name": "default", "configuration": {}}))
    with pytest.raises(ValueError) as err:
        write_raw_chunks(tmp_path, "big", np.zeros((4, 4), np.float32))
    assert str(err.value) == "array 'big': not the bytes → crc32c layout"
    with pytest.raises(ValueError) as err:
        write_raw_chunks(tmp_path, "raw", np.zeros((4, 5), np.float32))
    assert str(err.value) == "array 'raw': values (4, 5) float32 do not fit (4, 4) float32"
    with pytest.raises(ValueError, match="do not fit"):
        write_raw_chunks(tmp_path, "raw", np.zeros((4, 4), np.float64))


@pytest.mark.parametrize("value, expected", [("NaN", np.nan), ("Infinity", np.inf), ("-Infinity", -np.inf),
                                             (None, 0), (7, 7), ("0x7fc00000", 0), (0.5, 0.5)])
def test_fill_values_as_zarr_v3_spells_them(value, expected):
    got = fill_value(value, np.dtype("float32"))
    assert (np.isnan(got) and np.isnan(expected)) if isinstance(expected, float) and np.isnan(expected) else got == expected


@pytest.mark.parametrize("raw", [True, False])
def test_chunks_never_written_read_as_the_fill_value_and_a_short_chunk_is_named(tmp_path, monkeypatch, raw):
    import lfgraph.store.stores
    from lfgraph.store.chunkread import VerifiedChunks

    if raw:
        monkeypatch.setattr(lfgraph.store.stores, "RAW_FLOAT_BYTES", 0)
    lf = np.arange(6 * 7, dtype=np.float32).reshape(6, 7)
    path = tmp_path / "s.zarr"
    write_store(xr.Dataset({"lf": (("y", "x"), lf)}), path, provenance={})
    meta = json.loads((path / "lf" / "zarr.json").read_text())
    assert codec_names(meta) == (["bytes", "crc32c"] if raw else ["bytes", "blosc", "crc32c"])
    chunk = tuple(meta["chunk_grid"]["configuration"]["chunk_shape"])
    reader = VerifiedChunks(path, "lf", meta, dtype=np.float32)
    everything = (slice(None), slice(None))
    np.testing.assert_array_equal(reader._read(everything), lf)
    np.testing.assert_array_equal(reader._read((slice(1, 6, 3), 5)), lf[1:6:3, 5])
    np.testing.assert_array_equal(reader._read((slice(1, 6, 2), slice(6, None))), lf[1:6:2, 6:])
    assert reader._read((slice(3, 3), slice(None))).shape == (0, 7)
    first = path / "lf" / "c" / "0" / "0"
    data = first.read_bytes()
    if raw:
        short = data[:-8]  # one value short, with its own valid checksum
        first.write_bytes(short + integrity.crc32c(short).to_bytes(4, "little"))
        for key in (everything, (0, slice(0, 2))):  # whole chunk straight into the output, and a part of it
            with pytest.raises(CorruptStore) as err:
                reader._read(key)
            assert str(err.value).startswith(f"{path}: array 'lf' chunk c/0/0: {len(data) - 4} bytes, not one chunk")
    first.write_bytes(data[:3])
    with pytest.raises(CorruptStore) as err:
        reader._read((0, 0))
    assert str(err.value) == f"{path}: array 'lf' chunk c/0/0: checksum mismatch; the chunk is corrupt"
    if raw:  # a whole uncompressed chunk is read straight into the output: its size is checked first
        with pytest.raises(CorruptStore) as err:
            reader._read(everything)
        assert str(err.value) == f"{path}: array 'lf' chunk c/0/0: 3 bytes, not one chunk and its checksum"
    first.unlink()
    fill = fill_value(meta.get("fill_value"), np.dtype(np.float32))
    got = reader._read(everything)
    expected = lf.copy()
    expected[:chunk[0], :chunk[1]] = fill
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(reader._read((slice(0, 2), 0)), expected[0:2, 0])


@pytest.mark.parametrize("raw", [True, False])
def test_a_strided_read_touches_only_the_chunks_holding_its_elements(tmp_path, monkeypatch, raw):
    import zarr
    from zarr.codecs import BloscCodec, Crc32cCodec

    from lfgraph.store.chunkread import VerifiedChunks

    values = np.arange(8 * 3, dtype=np.float32).reshape(8, 3)
    codecs = (Crc32cCodec(),) if raw else (BloscCodec(cname="lz4"), Crc32cCodec())
    arr = zarr.create_array(str(tmp_path / "a"), shape=(8, 3), chunks=(2, 3), dtype="float32", compressors=codecs,
                            fill_value=np.nan, zarr_format=3)
    arr[...] = values
    (tmp_path / "a" / "c" / "1" / "0").write_bytes(b"corrupt")  # rows 2-3: rows 0 and 4 never need it
    meta = json.loads((tmp_path / "a" / "zarr.json").read_text())
    reader = VerifiedChunks(tmp_path, "a", meta, dtype=np.float32)
    np.testing.assert_array_equal(reader._read((slice(0, 8, 4), slice(None))), values[0:8:4])
    with pytest.raises(CorruptStore, match="chunk c/1/0"):
        reader._read((slice(0, 8, 3), slice(None)))  # row 3 is in it


def test_variables_with_cf_encoding_keep_zarrs_path(tmp_path):
    ds = xr.Dataset({"t": (("k",), np.arange(3.0), {"units": "days since 2000-01-01"}),
                     "plain": (("k",), np.arange(3.0))})
    path = tmp_path / "s.zarr"
    write_store(ds, path, provenance={})
    opened = xr.open_zarr(path, chunks=None, decode_times=False)
    fast = fast_variables(opened, path, check_metadata(path))
    from lfgraph.store.chunkread import VerifiedChunks

    assert isinstance(fast["plain"].variable._data.array, VerifiedChunks)
    assert not isinstance(getattr(fast["t"].variable._data, "array", None), VerifiedChunks)
    np.testing.assert_array_equal(fast["t"].values, [0.0, 1.0, 2.0])
