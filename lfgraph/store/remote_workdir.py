"""A workdir on object storage: its ownership marker, the prefixes a run will write, side files
and ``results.csv`` — the same refusals as on disk (:mod:`lfgraph.store.ownership`).

* The workdir prefix must be empty or carry lfgraph's workdir marker object
  (``{url}/.lfgraph-owner.json``, ``kind: workdir``), else the run is refused before anything is
  written (``--claim-workdir`` marks it, as on disk).
* Every node's store prefix and side-file prefix must be empty or lfgraph's
  (:func:`check_remote_plan_paths`), else the run is refused naming them.
* ``results.csv`` is one ``PUT`` (object writes are atomic: a reader sees the old or the new
  object), listed in the workdir marker first; one lfgraph did not write is never replaced.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from lfgraph.store.integrity import MARKER
from lfgraph.store.objectfs import RemoteLocation, connect
from lfgraph.store.ownership import HINT, NotOwned, WorkdirRefused
from lfgraph.store.remote import list_objects


def _marker(fs, location: RemoteLocation) -> dict | None:
    try:
        doc = json.loads(fs.cat_file(f"{location.path}/{MARKER}"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("written_by") == "lfgraph" else None


def _put_marker(fs, location: RemoteLocation, kind: str, **extra) -> None:
    doc = {"written_by": "lfgraph", "kind": kind, "state": "complete", **extra}
    fs.pipe_file(f"{location.path}/{MARKER}", json.dumps(doc, sort_keys=True).encode())


def prepare_remote_workdir(location: RemoteLocation, *, claim: bool = False) -> None:
    """Check that the workdir prefix can be reached and is lfgraph's (or empty), and mark it.

    Raises
    ------
    lfgraph.store.location.UnsupportedWorkdir
        Unknown protocol, missing backend, no such bucket, credentials refused (naming the URL).
    lfgraph.store.ownership.WorkdirRefused
        Objects lfgraph did not write under the prefix and no ``claim``.
    """
    fs = connect(location, check=True)
    marker = _marker(fs, location)
    if marker is not None and marker.get("kind") == "workdir":
        return
    if list_objects(fs, location) and not claim:
        raise WorkdirRefused(location.url, f"a prefix holding objects without lfgraph's workdir marker ({MARKER}); "
                                           "lfgraph writes only under a new or empty prefix or one it marked "
                                           "(choose another workdir, or pass --claim-workdir)")
    _put_marker(fs, location, "workdir", files=[])


def check_remote_plan_paths(tasks) -> None:
    """Raise :class:`NotOwned` naming every node prefix (store, side files) holding objects without
    lfgraph's marker, before a run writes anything."""
    problems = []
    fs = None
    for task in tasks:
        for location in (task.store, task.context.artifact_dir):
            fs = fs or connect(location, check=False)
            if list_objects(fs, location) and _marker(fs, location) is None:
                problems.append(location.url)
    if problems:
        more = f" (and {len(problems) - 1} more: {'; '.join(problems[1:6])})" if len(problems) > 1 else ""
        raise NotOwned(problems[0], f"objects under this prefix were not written by lfgraph; {HINT}{more}")


def upload_files(local: Path, location: RemoteLocation) -> None:
    """Replace the side-file prefix ``location`` by the files of the local folder ``local`` (the
    marker, listing them, last); an empty folder leaves no prefix."""
    fs = connect(location, check=False)
    old = list_objects(fs, location)
    if old and _marker(fs, location) is None:
        raise NotOwned(location.url, f"objects under this prefix were not written by lfgraph; {HINT}")
    names = sorted(p.relative_to(local).as_posix() for p in Path(local).rglob("*") if p.is_file()
                   and p.name != MARKER)
    if old:
        fs.rm([f"{location.path}/{MARKER}"] + [f"{location.path}/{rel}" for rel in old])
    for rel in names:
        fs.put_file(os.fspath(Path(local) / rel), f"{location.path}/{rel}")
    if names:
        _put_marker(fs, location, "files", files=names)


def write_remote_text(workdir: RemoteLocation, name: str, text: str) -> RemoteLocation:
    """Write ``{workdir}/{name}`` (one PUT), refusing an object there that lfgraph did not write."""
    fs = connect(workdir, check=False)
    marker = _marker(fs, workdir) or {"kind": "workdir", "files": []}
    key = f"{workdir.path}/{name}"
    if fs.exists(key) and name not in (marker.get("files") or []):
        raise NotOwned(f"{workdir.url}/{name}", f"not written by lfgraph (not in the workdir's {MARKER}); {HINT}")
    if name not in (marker.get("files") or []):
        _put_marker(fs, workdir, "workdir", files=sorted({*(marker.get("files") or []), name}))
    fs.pipe_file(key, text.encode("utf-8"))
    return workdir / name
