"""Property-based fuzzing (hypothesis) of the readers and the pipeline/catalog loader.

Every input either reads or fails with the project's own error naming the file: a
:class:`lfgraph.errors.InputError` (``LytroFormatError`` for Lytro files) for data files, a
:class:`lfgraph.config.errors.ConfigErrors` whose every entry names the pipeline or catalog for
YAML. Never a raw ``TypeError`` / ``KeyError`` / ``RecursionError``, never a hang or a huge
allocation (sizes read from files are bounded first). Deterministic (``derandomize``) and bounded:
all of this file runs in well under 30 s.
"""

from __future__ import annotations

import copy
import json
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

import hypothesis  # noqa: E402 - a test requirement ([test] extra): a missing one fails, never skips
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from lfgraph.config.errors import ConfigErrors  # noqa: E402
from lfgraph.errors import InputError  # noqa: E402
from lfgraph_plugins.lytro.capture import load_lfr  # noqa: E402
from lfgraph_plugins.lytro.errors import LytroFormatError  # noqa: E402
from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata  # noqa: E402
from lfgraph_plugins.lytro.illum_models import IllumRawFormat  # noqa: E402
from lfgraph_plugins.lytro.sections import encode_payload, sha1_ref, write_container  # noqa: E402
from lfgraph_plugins.readers.hci4d import load_hci4d  # noqa: E402
from lfgraph_plugins.readers.pattern import scan_view_grid  # noqa: E402

FUZZ = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
COUNTS: dict[str, dict[str, int]] = {}  # per category: inputs tried, read fine, clear errors (-s prints)
_CURRENT: list[str] = [""]


def _count(name: str) -> None:
    COUNTS.setdefault(name, {"tried": 0, "read": 0, "clear error": 0})["tried"] += 1
    _CURRENT[0] = name


def _outcome(kind: str) -> None:
    COUNTS[_CURRENT[0]][kind] += 1


# --- Lytro LFR: well-formed container, valid SHA-1s, hostile metadata ------------------------

BASE_MD = illum_picture_metadata(raw=IllumRawFormat(width=8, height=4))
RAW = bytes(8 * 4 * 5 // 4)

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)


def _paths(doc, prefix=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))


PATHS = sorted(_paths(BASE_MD))


def _write_lfr(folder: Path, meta_bytes: bytes, payload: bytes = RAW) -> Path:
    toc = {"frames": [{"frame": {"metadataRef": sha1_ref(meta_bytes), "imageRef": sha1_ref(payload)}}]}
    path = folder / "capture.LFR"
    write_container(path, toc, [meta_bytes, payload], toc_index=2)
    return path


def _assert_reads_or_names(path: Path, read, error=InputError):
    try:
        read(path)
    except error as exc:
        assert str(path) in str(exc), f"error does not name the file: {exc}"
        _outcome("clear error")
    except FileNotFoundError as exc:
        assert str(path) in str(exc)
        _outcome("clear error")
    else:
        _outcome("read")


@FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(PATHS), json_values), min_size=1, max_size=3))
def test_lfr_metadata_values(edits):
    _count("LFR metadata values")
    md = copy.deepcopy(BASE_MD)
    for path, value in edits:
        node = md
        for key in path[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node[path[-1]] = value
    with tempfile.TemporaryDirectory() as tmp:
        _assert_reads_or_names(_write_lfr(Path(tmp), json.dumps(md).encode()), load_lfr, LytroFormatError)


@FUZZ
@given(doc=json_values, depth=st.integers(0, 3000))
def test_lfr_metadata_documents(doc, depth):
    _count("LFR metadata documents")
    text = "[" * depth + json.dumps(doc) + "]" * depth
    with tempfile.TemporaryDirectory() as tmp:
        _assert_reads_or_names(_write_lfr(Path(tmp), text.encode()), load_lfr, LytroFormatError)


@FUZZ
@given(data=st.data())
def test_lfr_bytes(data):
    """Flipped, inserted, deleted bytes and truncations of a valid file."""
    _count("LFR bytes")
    with tempfile.TemporaryDirectory() as tmp:
        path = _write_lfr(Path(tmp), encode_payload(BASE_MD))
        blob = bytearray(path.read_bytes())
        for _ in range(data.draw(st.integers(1, 4))):
            at = data.draw(st.integers(0, len(blob)))
            kind = data.draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
            if kind == "flip" and at < len(blob):
                blob[at] ^= 1 << data.draw(st.integers(0, 7))
            elif kind == "insert":
                blob[at:at] = data.draw(st.binary(min_size=1, max_size=8))
            elif kind == "delete":
                del blob[at:at + data.draw(st.integers(1, 8))]
            else:
                del blob[at:]
        path.write_bytes(bytes(blob))
        _assert_reads_or_names(path, load_lfr, LytroFormatError)


# --- HCI scene folders: parameters.cfg and view files ------------------------------------------

def _png(path: Path, value: int) -> None:
    cv2.imwrite(str(path), np.full((4, 5, 3), value, np.uint8))


cfg_values = st.one_of(st.integers(-5, 10**12).map(str), st.text(max_size=8), st.just("2"), st.just("1e9"))


@FUZZ
@given(rows=cfg_values, cols=cfg_values, extra=st.text(max_size=40), views=st.integers(1, 6),
       garbage=st.booleans(), raw_cfg=st.booleans())
def test_hci_parameters_and_views(rows, cols, extra, views, garbage, raw_cfg):
    _count("HCI folders")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "scene"
        folder.mkdir()
        for i in range(views):
            _png(folder / f"input_Cam{i:03d}.png", 10 * i)
        if garbage:
            (folder / "input_Cam001.png").write_bytes(b"\x89PNG\r\n\x1a\n" + extra.encode()[:20])
        cfg = extra if raw_cfg else f"[extrinsics]\nnum_cams_x = {cols}\nnum_cams_y = {rows}\n{extra}\n"
        (folder / "parameters.cfg").write_text(cfg)
        try:
            load_hci4d(folder)
        except InputError as exc:
            assert str(folder) in str(exc), exc
            _outcome("clear error")
        else:
            _outcome("read")


@FUZZ
@given(names=st.lists(st.tuples(st.integers(0, 10**9), st.integers(0, 10**9)), min_size=1, max_size=6),
       views=st.none() | st.tuples(st.integers(1, 10**6), st.integers(1, 10**6)),
       index_base=st.integers(0, 2))
def test_view_folder_names(names, views, index_base):
    _count("view folders")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for r, c in names:
            (folder / f"v_{r}_{c}.png").write_bytes(b"")
        try:
            scan_view_grid(folder, "v_{row}_{col}.png", views=views, index_base=index_base)
        except InputError as exc:
            assert str(folder) in str(exc), exc
            _outcome("clear error")
        else:
            _outcome("read")


# --- pipeline and catalog YAML ----------------------------------------------------------------

PIPELINE = """catalog: catalog.yaml
workdir: work
stages:
  views:
    plugin: select-views
    inputs: {lf: source}
    params: {drop_border: 1}
"""
CATALOG = """captures:
  scene:
    driver: synthetic-scene
    args: {size: [16, 16]}
"""


@pytest.fixture(scope="module")
def registry():
    import warnings

    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_plugins().registry


@FUZZ
@given(which=st.sampled_from(["pipeline", "catalog"]), data=st.data())
def test_pipeline_and_catalog_yaml(registry, which, data):
    from lfgraph.plan.compile import compile_pipeline

    _count("pipeline/catalog YAML")
    text = PIPELINE if which == "pipeline" else CATALOG
    pieces = [":", "{", "}", "[", "]", "- ", "\n  ", "&a ", "*a", "!!python/object:os.system ", "\t", "null",
              "1e999", "'", '"', "<<: *a", "~", "\x00", "é", "stages", "inputs", "source", "9" * 30]
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(text)))
        if data.draw(st.booleans()):
            text = text[:at] + data.draw(st.sampled_from(pieces) | st.text(max_size=4)) + text[at:]
        else:
            text = text[:at] + text[at + data.draw(st.integers(1, 6)):]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "pipeline.yaml").write_text(text if which == "pipeline" else PIPELINE)
        (folder / "catalog.yaml").write_text(text if which == "catalog" else CATALOG)
        try:
            compile_pipeline(folder / "pipeline.yaml", registry)
        except ConfigErrors as exc:
            assert exc.errors
            for err in exc.errors:  # each names a file (the pipeline, the catalog or one it names)
                assert err.file.startswith(str(folder)) and err.file.endswith(".yaml") or "catalog" in err.file, err
                assert err.message
            _outcome("clear error")
        else:
            _outcome("read")


def test_fuzz_counts_are_reported(capsys):
    """Not a property: prints how many inputs each category tried (run with -s)."""
    with capsys.disabled():
        print("\nfuzz inputs tried:", COUNTS)
