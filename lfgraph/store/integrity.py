"""What lfgraph decodes and how it knows a store is intact: codec allow-list, manifest, checksums.

Every array lfgraph writes is zarr v3 with a codec pipeline ending in ``crc32c`` (see
:data:`lfgraph.store.stores.CODECS`), so every chunk file ends in the CRC-32C of the bytes before it.
At completion the writer records a manifest in the store's ownership marker (every file's
size, plus the CRC-32C of every metadata file). :func:`check_store` then tells, without
decoding anything, whether a store is exactly what lfgraph wrote:

* :func:`check_metadata` reads the raw JSON metadata (never through a codec) and refuses any
  data type or codec outside :data:`ALLOWED_DATA_TYPES` / :data:`ALLOWED_CODECS` — object
  dtypes and ``pickle`` included, whatever ``NUMCODECS_ALLOW_UNSAFE_PICKLE_DECODE`` says — with
  an :class:`UnsafeStore` naming store, array and codec;
* the manifest must match the files on disk (nothing missing, added, resized; metadata
  unchanged), else :class:`CorruptStore`;
* with ``chunks=True`` every chunk's trailing checksum is recomputed (one pass over the stored,
  compressed bytes at CRC-32C speed); a mismatch names the store and the chunk.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import crc32c as _crc32c

#: The marker file lfgraph writes in each workdir, store and side-file folder it owns.
MARKER = ".lfgraph-owner.json"
#: Store layout version; stores of another (older) format are recomputed, never reused.
STORE_FORMAT = 2

#: Codecs lfgraph will decode (zarr v3 names). Everything else — ``numcodecs.pickle``, any
#: ``numcodecs.*`` wrapper, an unknown name — is refused before a byte of data is read.
ALLOWED_CODECS = frozenset({"bytes", "transpose", "zstd", "blosc", "gzip", "crc32c", "vlen-utf8",
                            "vlen-bytes", "sharding_indexed"})
#: The checksum codec every array must end with.
CHECKSUM_CODEC = "crc32c"
#: zarr v3 data types lfgraph will decode: fixed-size numbers, booleans, UTF-8 / byte strings
#: and numpy datetimes. No object dtype exists in this list.
ALLOWED_DATA_TYPES = frozenset(
    {"bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
     "float16", "float32", "float64", "complex64", "complex128", "string", "bytes",
     "fixed_length_utf32", "numpy.datetime64", "numpy.timedelta64"})
#: Metadata files of zarr v2 (never written by lfgraph).
V2_METADATA = (".zarray", ".zgroup", ".zattrs", ".zmetadata")


class StoreError(Exception):
    """A store (or path) lfgraph must not trust or touch; ``path`` names it."""

    def __init__(self, path: Path | str, message: str):
        super().__init__(f"{path}: {message}")
        self.path, self.reason = Path(path), message


class UnsafeStore(StoreError):
    """The metadata asks for a data type or codec outside the allow-list (or zarr v2)."""


class CorruptStore(StoreError):
    """The store is not what lfgraph wrote: marker, manifest or a chunk's checksum disagree."""


def crc32c(data: bytes | memoryview) -> int:
    """CRC-32C of ``data`` (the checksum zarr's ``crc32c`` codec appends, little-endian)."""
    return int(_crc32c.crc32c(data))


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The JSON of ``folder``'s ownership marker when it is lfgraph's, else ``None``."""
    try:
        marker = json.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(marker, dict) or marker.get("written_by") != "lfgraph":
        return None
    return marker


def list_files(folder: Path) -> dict[str, int]:
    """``{relative path: size}`` of every file below ``folder`` except the marker (symlinks too,
    not followed): one ``scandir`` per folder, one ``lstat`` per file."""
    out: dict[str, int] = {}
    pending = [(os.fspath(folder), "")]
    while pending:
        root, prefix = pending.pop()
        try:
            entries = list(os.scandir(root))
        except OSError:  # like os.walk: a folder that cannot be listed lists nothing
            continue
        for entry in entries:
            rel = prefix + entry.name
            if entry.is_dir(follow_symlinks=False):
                pending.append((entry.path, rel + "/"))
            elif rel != MARKER:
                out[rel] = entry.stat(follow_symlinks=False).st_size
    return out


def store_manifest(folder: Path) -> dict[str, list]:
    """The manifest of a freshly written store: ``{file: [size, crc32c of metadata or None]}``."""
    files = list_files(folder)
    return {rel: [size, crc32c((Path(folder) / rel).read_bytes()) if _is_metadata(rel) else None]
            for rel, size in sorted(files.items())}


def _is_metadata(rel: str) -> bool:
    return rel.rsplit("/", 1)[-1] == "zarr.json"


def check_metadata(path: Path, files: dict[str, int] | None = None) -> dict[str, dict]:
    """``{array name: zarr v3 array metadata}`` of a store, read as JSON, refused if unsafe.

    Every ``zarr.json`` below ``path`` and the consolidated metadata of the root are checked;
    zarr v2 metadata is looked at only to name what it asks for. ``files`` (the store's
    :func:`list_files`, when the caller has it) saves walking the store again.

    Raises
    ------
    UnsafeStore
        A data type or codec outside the allow-list (naming store, array and codec), or a zarr
        v2 store.
    CorruptStore
        Metadata that is not readable JSON.
    """
    path = Path(path)
    v2 = list(_walk_named(path, V2_METADATA, files))
    if v2:
        for f in v2:
            _check_v2(path, f)
        raise UnsafeStore(path, "a zarr v2 store; lfgraph writes and reads only zarr v3 stores "
                                "with checksummed chunks")
    root = _load_json(path, path / "zarr.json")
    if root.get("zarr_format") != 3 or root.get("node_type") != "group":
        raise UnsafeStore(path, "not a zarr v3 group (zarr.json has no zarr_format 3 group)")
    arrays: dict[str, dict] = {}
    for f in _walk_named(path, ("zarr.json",), files):
        if f == path / "zarr.json":
            continue
        meta = _load_json(path, f)
        name = f.parent.relative_to(path).as_posix()
        if meta.get("node_type") == "array":
            arrays[name] = meta
    consolidated = (root.get("consolidated_metadata") or {}).get("metadata") or {}
    if not isinstance(consolidated, dict):
        raise CorruptStore(path, "zarr.json: consolidated metadata is not a mapping")
    for name, meta in consolidated.items():
        if isinstance(meta, dict) and meta.get("node_type") == "array":
            _check_array(path, name, meta)
    for name, meta in arrays.items():
        _check_array(path, name, meta)
    return arrays


def check_store(path: Path, *, chunks: bool = False) -> dict[str, Any]:
    """Check that ``path`` is a complete store exactly as lfgraph wrote it; return its marker.

    Parameters
    ----------
    path : pathlib.Path
        A store folder.
    chunks : bool, keyword-only
        Also recompute every chunk's checksum (reads the stored bytes once).

    Raises
    ------
    CorruptStore
        No complete lfgraph marker, a format of another lfgraph version, files missing, added
        or resized, changed metadata, or a chunk whose checksum does not match (named).
    UnsafeStore
        See :func:`check_metadata`.
    """
    path = Path(path)
    if not path.is_dir() or path.is_symlink():
        raise CorruptStore(path, "not a store folder")
    marker = read_marker(path)
    if marker is None or marker.get("kind") != "store":
        raise CorruptStore(path, f"no lfgraph store marker ({MARKER}): not written by lfgraph")
    if marker.get("state") != "complete":
        raise CorruptStore(path, "the write of this store was never completed")
    if marker.get("format") != STORE_FORMAT:
        raise CorruptStore(path, f"store format {marker.get('format')!r} of another lfgraph version "
                                 f"(this one writes format {STORE_FORMAT})")
    manifest = marker.get("files")
    if not isinstance(manifest, dict):
        raise CorruptStore(path, "the marker has no manifest")
    on_disk = list_files(path)
    for rel in sorted(set(on_disk) - set(manifest)):
        raise CorruptStore(path / rel, "a file lfgraph did not write inside the store")
    for rel, entry in sorted(manifest.items()):
        if rel not in on_disk:
            raise CorruptStore(path, f"{rel} is missing (listed in the manifest)")
        if not isinstance(entry, list) or len(entry) != 2 or on_disk[rel] != entry[0]:
            raise CorruptStore(path, f"{rel}: size {on_disk[rel]} bytes, the manifest says {entry!r}")
        if entry[1] is not None and crc32c((path / rel).read_bytes()) != entry[1]:
            raise CorruptStore(path, f"{rel}: metadata changed since lfgraph wrote it (checksum mismatch)")
    arrays = check_metadata(path, on_disk)
    for name, meta in arrays.items():
        codecs = meta.get("codecs") or []
        if not codecs or codecs[-1].get("name") != CHECKSUM_CODEC:
            raise CorruptStore(path, f"array {name!r} has no {CHECKSUM_CODEC} checksum codec")
    if chunks:
        verify_chunks(path, arrays, manifest)
    return marker


def verify_chunks(path: Path, arrays: dict[str, dict], manifest: dict[str, Any]) -> int:
    """Recompute the trailing CRC-32C of every chunk file in the manifest; return the count."""
    count = 0
    for rel in sorted(manifest):
        if _is_metadata(rel):
            continue
        array = _owning_array(rel, arrays)
        if array is None:
            raise CorruptStore(path, f"{rel} belongs to no array of the store")
        data = (Path(path) / rel).read_bytes()
        chunk = rel[len(array) + 1:]
        if len(data) < 4:
            raise CorruptStore(path, f"array {array!r} chunk {chunk}: {len(data)} bytes, too short for a checksum")
        stored = int.from_bytes(data[-4:], "little")
        computed = crc32c(memoryview(data)[:-4])
        if stored != computed:
            raise CorruptStore(path, f"array {array!r} chunk {chunk}: checksum mismatch (stored "
                                     f"{stored:#010x}, computed {computed:#010x}); the chunk is corrupt")
        count += 1
    return count


def _owning_array(rel: str, arrays: dict[str, dict]) -> str | None:
    for name in arrays:
        if rel == f"{name}/c" or rel.startswith(f"{name}/c/"):
            return name
    return None


def _walk_named(path: Path, names: tuple[str, ...], listed: dict[str, int] | None = None):
    if listed is not None:
        for rel in sorted(listed):
            if rel.rsplit("/", 1)[-1] in names:
                yield path / rel
        return
    for root, _, files in os.walk(path):
        for name in files:
            if name in names:
                yield Path(root) / name


def _load_json(store: Path, f: Path) -> dict:
    try:
        doc = json.loads(f.read_text())
    except FileNotFoundError:
        raise CorruptStore(store, f"{f.relative_to(store)} is missing") from None
    except (OSError, ValueError) as exc:
        raise CorruptStore(store, f"{f.relative_to(store)}: unreadable metadata ({exc})") from None
    if not isinstance(doc, dict):
        raise CorruptStore(store, f"{f.relative_to(store)}: metadata is not a JSON object")
    return doc


def _name_of(item: Any) -> str:
    if isinstance(item, str):
        return item
    if isinstance(item, dict):
        return str(item.get("name", item.get("id", item)))
    return repr(item)


def _check_array(store: Path, name: str, meta: dict) -> None:
    dtype = meta.get("data_type")
    dtype_name = _name_of(dtype)
    if dtype_name not in ALLOWED_DATA_TYPES:
        raise UnsafeStore(store, f"array {name!r} has data type {dtype_name!r}, which lfgraph does not "
                                 f"decode (allowed: {', '.join(sorted(ALLOWED_DATA_TYPES))})")
    for codec in _codecs(meta.get("codecs")):
        cname = _name_of(codec)
        if cname not in ALLOWED_CODECS:
            raise UnsafeStore(store, f"array {name!r} uses codec {cname!r}, which lfgraph never decodes "
                                     f"(allowed: {', '.join(sorted(ALLOWED_CODECS))})")


def _codecs(codecs: Any):
    """Every codec of a pipeline, the inner and index codecs of a shard included."""
    for codec in codecs if isinstance(codecs, list) else [codecs]:
        yield codec
        config = codec.get("configuration") if isinstance(codec, dict) else None
        if isinstance(config, dict):
            for key in ("codecs", "index_codecs"):
                if key in config:
                    yield from _codecs(config[key])


def _check_v2(store: Path, f: Path) -> None:
    """Name an object dtype or a codec outside the allow-list in zarr v2 metadata."""
    try:
        doc = json.loads(f.read_text())
    except (OSError, ValueError):
        return
    entries = doc.get("metadata", {}) if f.name == ".zmetadata" and isinstance(doc, dict) else {
        f"{f.parent.relative_to(store).as_posix()}/.zarray": doc}
    for key, meta in (entries.items() if isinstance(entries, dict) else []):
        if not key.endswith(".zarray") or not isinstance(meta, dict):
            continue
        name = key[: -len("/.zarray")] if "/" in key else "."
        dtype = meta.get("dtype")
        items = [meta.get("compressor")] + list(meta.get("filters") or [])
        for codec in [c for c in items if c]:
            cid = _name_of(codec)
            if cid not in ALLOWED_CODECS:
                raise UnsafeStore(store, f"array {name!r} uses codec {cid!r}, which lfgraph never decodes "
                                         "(zarr v2 store)")
        if isinstance(dtype, str) and "O" in dtype or isinstance(dtype, list):
            raise UnsafeStore(store, f"array {name!r} has object/structured dtype {dtype!r}, which lfgraph "
                                     "never decodes (zarr v2 store)")
