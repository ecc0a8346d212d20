"""Stores and side files: atomic replacement, completion marks, fingerprints, crash leftovers."""

import json
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from lfgraph.store import replace as store_mod
from lfgraph.plan.compile import compile_pipeline
from lfgraph.run.execute import run_plan
from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED
from lfgraph.model import ATTR_COMPLETE, ATTR_FINGERPRINT
from lfgraph.store.ownership import write_marker
from lfgraph.store.stores import is_complete, read_attrs, write_store


def _run(proj, registry, **kw):
    results = run_plan(compile_pipeline(proj / "pipeline.yaml", registry, captures=kw.pop("captures", ["cap-a"])),
                       progress=False, **kw)
    return {(r.capture, r.node): r for r in results}


def _leftovers(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if "~" in p.name]


def _names(folder: Path) -> list[str]:
    """What a folder holds, lock files aside (they stay: removing them would race with waiters)."""
    return sorted(p.name for p in folder.iterdir() if not p.name.endswith(".lock"))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _ds(value: float) -> xr.Dataset:
    return xr.Dataset({"a": (("u", "y"), np.full((2, 3), value, np.float32))})


def test_interrupted_write_keeps_the_previous_store_and_no_temporaries(tmp_path, monkeypatch):
    path = tmp_path / "cap" / "node.zarr"
    write_store(_ds(1.0), path, provenance={ATTR_FINGERPRINT: "one"})
    calls = []

    def broken(*args, **kwargs):  # fails after data and attrs (incl. the completion mark) are written
        calls.append(args)
        raise OSError("disk full while consolidating")

    monkeypatch.setattr(zarr, "consolidate_metadata", broken)
    with pytest.raises(OSError, match="disk full"):
        write_store(_ds(2.0), path, provenance={ATTR_FINGERPRINT: "two"})
    assert calls, "the failure was injected after the data were written"
    assert read_attrs(path)[ATTR_FINGERPRINT] == "one" and is_complete(path, "one")
    np.testing.assert_array_equal(xr.open_zarr(path)["a"].values, 1.0)
    assert _names(path.parent) == ["node.zarr"], "no temporary left"


def test_failed_rename_into_place_puts_the_previous_store_back(tmp_path, monkeypatch):
    path = tmp_path / "node.zarr"
    write_store(_ds(1.0), path, provenance={ATTR_FINGERPRINT: "one"})
    real_rename = Path.rename

    def rename(self, target):
        if ".tmp~" in self.name:
            raise OSError("rename refused")
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", rename)
    with pytest.raises(OSError, match="rename refused"):
        write_store(_ds(2.0), path, provenance={ATTR_FINGERPRINT: "two"})
    monkeypatch.undo()
    assert is_complete(path, "one")
    np.testing.assert_array_equal(xr.open_zarr(path)["a"].values, 1.0)
    assert _names(tmp_path) == ["node.zarr"]


def test_complete_store_with_another_fingerprint_is_recomputed(toy_project, registry):
    assert {r.status for r in _run(toy_project, registry).values()} == {COMPUTED}
    store = toy_project / "work" / "cap-a" / "scaled.zarr"
    zarr.open_group(str(store), mode="r+").attrs[ATTR_FINGERPRINT] = "stale"
    zarr.consolidate_metadata(str(store))
    s = _run(toy_project, registry)
    assert s[("cap-a", "source")].status == REUSED
    assert s[("cap-a", "scaled")].status == COMPUTED and s[("cap-a", "mean")].status == REUSED
    assert read_attrs(store)[ATTR_FINGERPRINT] != "stale"


@pytest.mark.parametrize("leftover", ["no completion mark", "completion mark false"])
def test_store_folder_without_completion_mark_is_recomputed_not_reused(toy_project, registry, leftover):
    _run(toy_project, registry)
    store = toy_project / "work" / "cap-a" / "scaled.zarr"
    fingerprint = read_attrs(store)[ATTR_FINGERPRINT]
    group = zarr.open_group(str(store), mode="r+")
    if leftover == "no completion mark":  # e.g. written by a crashed older engine
        del group.attrs[ATTR_COMPLETE]
    elif leftover == "completion mark false":
        group.attrs[ATTR_COMPLETE] = False
    zarr.consolidate_metadata(str(store))
    assert not is_complete(store, fingerprint)
    s = _run(toy_project, registry)
    assert s[("cap-a", "scaled")].status == COMPUTED, s
    assert is_complete(store, fingerprint)
    assert not _leftovers(toy_project / "work")


def test_leftovers_of_a_killed_writer_are_tidied_and_a_moved_aside_store_restored(toy_project, registry):
    _run(toy_project, registry)
    cap = toy_project / "work" / "cap-a"
    host, dead = store_mod.HOST, _dead_pid()
    # a temporary of a killed writer, and the previous store it had moved aside before dying
    tmp = cap / f".scaled.zarr.tmp~{host}~{dead}~0badc0de"
    tmp.mkdir()
    write_marker(tmp, "store", state="writing")
    (tmp / "zarr.json").write_text("{}")
    (cap / "scaled.zarr").rename(cap / f".scaled.zarr.old~{host}~{dead}~0badc0de")
    # something named like a temporary that lfgraph did not write (no marker) is never touched
    alien = cap / f".mean.zarr.tmp~{host}~{dead}~0000abcd"
    alien.mkdir()
    (alien / "mine.txt").write_text("user data")
    s = _run(toy_project, registry)
    assert s[("cap-a", "scaled")].status == REUSED, "the moved-aside complete store was put back"
    assert not tmp.exists() and (alien / "mine.txt").read_text() == "user data"
    shutil.rmtree(alien)
    assert not _leftovers(toy_project / "work")


def test_failing_stage_keeps_its_previous_side_files(toy_project, registry):
    pipeline = toy_project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text() + "  note:\n    plugin: toy-note\n    inputs: {lf: source}\n"
                        "    params: {text: first}\n")
    s = _run(toy_project, registry)
    note = toy_project / "work" / "cap-a" / "note.files" / "note.txt"
    assert s[("cap-a", "note")].status == COMPUTED and note.read_text() == "first"
    pipeline.write_text(pipeline.read_text().replace("{text: first}", "{text: second, fail: true}"))
    s = _run(toy_project, registry)
    assert s[("cap-a", "note")].status == FAILED
    assert "note told to fail after writing its file" in s[("cap-a", "note")].error
    assert note.read_text() == "first", "the earlier side file is untouched"
    assert is_complete(note.parent.parent / "note.zarr")
    assert not _leftovers(toy_project / "work")
    pipeline.write_text(pipeline.read_text().replace("{text: second, fail: true}", "{text: third}"))
    assert _run(toy_project, registry)[("cap-a", "note")].status == COMPUTED
    assert note.read_text() == "third"


def test_killed_side_file_writer_makes_the_node_recompute(toy_project, registry):
    pipeline = toy_project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text() + "  note:\n    plugin: toy-note\n    inputs: {lf: source}\n")
    _run(toy_project, registry)
    cap = toy_project / "work" / "cap-a"
    mark = cap / f".note.files.pending~{store_mod.HOST}~{_dead_pid()}~0badc0de"
    mark.write_text(json.dumps({"written_by": "lfgraph", "kind": "pending"}))  # a killed writer's
    s = _run(toy_project, registry)
    assert s[("cap-a", "note")].status == COMPUTED and s[("cap-a", "scaled")].status == REUSED
    assert not mark.exists() and not _leftovers(toy_project / "work")
    assert _run(toy_project, registry)[("cap-a", "note")].status == REUSED


def test_concurrent_writes_to_different_stores(tmp_path):
    errors = []

    def write(i):
        try:
            for rep in range(3):
                write_store(_ds(float(i * 10 + rep)), tmp_path / f"cap-{i % 3}" / f"n{i}.zarr",
                            provenance={ATTR_FINGERPRINT: f"{i}-{rep}"})
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for i in range(8):
        path = tmp_path / f"cap-{i % 3}" / f"n{i}.zarr"
        assert is_complete(path, f"{i}-2")
        np.testing.assert_array_equal(xr.open_zarr(path)["a"].values, i * 10 + 2)
    assert not _leftovers(tmp_path)
