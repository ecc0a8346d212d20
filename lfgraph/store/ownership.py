"""Never delete what lfgraph did not write: ownership markers on workdirs, stores and side files.

lfgraph writes a marker file (:data:`lfgraph.store.integrity.MARKER`) in every folder it owns:

* the **workdir** (``kind: workdir``): a run refuses a non-empty folder without it unless told
  ``claim=True`` (``lfgraph run --claim-workdir``), and never uses ``/`` or a system folder;
* every **store** ``{node}.zarr`` (``kind: store``) and its temporaries: the manifest of every
  file written;
* every **side-file folder** ``{node}.files`` (``kind: files``): every file the stage wrote
  with its size and CRC-32C (``state: writing`` while the stage runs; verified on reuse by
  :mod:`lfgraph.store.sidefiles`).

:func:`check_replaceable` is asked before anything at a node's paths is moved, replaced or
removed: a path without lfgraph's marker (a user's file or folder, a plain file named
``{node}.zarr``, a zarr store lfgraph did not write) or an owned folder holding a file that is
not in its marker's list is refused with :class:`NotOwned` naming the path, and nothing is
touched.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

from lfgraph.store.integrity import MARKER, StoreError, list_files, read_marker
from lfgraph.store.sidefiles import files_manifest

#: Folders that are never a workdir (and whose insides are never one either).
SYSTEM_TREES = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc",
                "/sbin", "/sys", "/usr")
#: Folders that are never a workdir themselves (their subfolders may be).
SYSTEM_FOLDERS = ("/", "/home", "/media", "/mnt", "/opt", "/root", "/run", "/srv", "/tmp", "/var")

HINT = "lfgraph replaces only what it wrote; move it away or delete it, then rerun"
#: Files lfgraph writes at the top of a workdir (checked before a run, listed in its marker).
WORKDIR_FILES = ("results.csv", "profile.csv")


class NotOwned(StoreError):
    """A path lfgraph would have to replace or remove but cannot prove it wrote."""


class WorkdirRefused(StoreError):
    """A workdir lfgraph will not write into."""


def write_marker(folder: Path, kind: str, *, state: str = "complete", **extra: Any) -> None:
    """Write ``folder``'s ownership marker (atomically: a temporary file renamed into place)."""
    doc = {"written_by": "lfgraph", "kind": kind, "state": state, **extra}
    tmp = Path(folder) / f"{MARKER}.{uuid.uuid4().hex[:8]}~"
    tmp.write_text(json.dumps(doc, sort_keys=True))
    os.replace(tmp, Path(folder) / MARKER)


def check_workdir_location(workdir: Path) -> None:
    """Raise :class:`WorkdirRefused` for ``/``, a system folder or the home folder itself."""
    path = Path(os.path.realpath(workdir))
    text = path.as_posix()
    home = os.path.realpath(os.path.expanduser("~"))
    if text in SYSTEM_FOLDERS or text == home:
        raise WorkdirRefused(workdir, f"{'the home folder' if text == home else 'a system folder'}; "
                                      "lfgraph never uses it as a workdir (choose a folder of its own)")
    for tree in SYSTEM_TREES:
        if text == tree or text.startswith(tree + "/"):
            raise WorkdirRefused(workdir, f"inside the system folder {tree}; lfgraph never writes there")


def prepare_workdir(workdir: Path, *, claim: bool = False) -> None:
    """Make ``workdir`` lfgraph's (create it, or check and mark it) before anything is written.

    Parameters
    ----------
    workdir : pathlib.Path
        The run's workdir.
    claim : bool, keyword-only
        Accept a non-empty folder without lfgraph's marker and mark it (``--claim-workdir``).
        Paths in it that lfgraph did not write are still never replaced.

    Raises
    ------
    WorkdirRefused
        ``/`` or a system folder, a file, or a non-empty folder without the marker (unless
        ``claim``); a workdir written by lfgraph before markers existed counts as one.
    """
    workdir = Path(workdir)
    check_workdir_location(workdir)
    if os.path.lexists(workdir) and not workdir.is_dir():
        raise WorkdirRefused(workdir, "exists and is not a folder")
    if workdir.is_dir():
        marker = read_marker(workdir)
        if marker is not None and marker.get("kind") == "workdir":
            for name in WORKDIR_FILES:
                check_workdir_file(workdir, name)
            return
        if any(workdir.iterdir()) and not claim:
            raise WorkdirRefused(
                workdir, f"a non-empty folder without lfgraph's workdir marker ({MARKER}); lfgraph "
                         "writes only into a new or empty folder or one it marked. A workdir written by "
                         "an older lfgraph (before markers) holds only caches that would be recomputed: "
                         "delete it, choose another --workdir, or pass --claim-workdir to use this "
                         "folder anyway (paths lfgraph did not write are still never replaced)")
    workdir.mkdir(parents=True, exist_ok=True)
    for name in WORKDIR_FILES:
        check_workdir_file(workdir, name, marker={})
    write_marker(workdir, "workdir", files=[])


def check_workdir_file(workdir: Path, name: str, *, marker: dict | None = None) -> None:
    """Raise :class:`NotOwned` if ``workdir/name`` exists but lfgraph's workdir marker does not
    list it (a user's file where lfgraph would write, e.g. ``results.csv``)."""
    path = Path(workdir) / name
    if not os.path.lexists(path):
        return
    marker = read_marker(workdir) if marker is None else marker
    listed = (marker or {}).get("files") or []
    if path.is_symlink() or not path.is_file() or name not in listed:
        raise NotOwned(path, f"not written by lfgraph (not in the workdir's {MARKER}); {HINT}")


def record_workdir_file(workdir: Path, name: str) -> None:
    """List ``name`` in the workdir marker as a file lfgraph wrote (call before writing it)."""
    marker = read_marker(workdir) or {}
    files = sorted(set(marker.get("files") or []) | {name})
    if files != marker.get("files"):
        write_marker(workdir, "workdir", files=files)


def check_replaceable(path: Path, kind: str) -> None:
    """Raise :class:`NotOwned` unless lfgraph may replace or remove ``path``.

    ``path`` may be absent, or an lfgraph folder of this ``kind`` (``store`` or ``files``)
    whose every file is one its marker lists (an interrupted side-file folder, ``state:
    writing``, counts as wholly lfgraph's).
    """
    path = Path(path)
    if not os.path.lexists(path):
        return
    if path.is_symlink():
        raise NotOwned(path, f"a symlink lfgraph did not make; {HINT}")
    if not path.is_dir():
        raise NotOwned(path, f"a file lfgraph did not write (it writes a folder here); {HINT}")
    marker = read_marker(path)
    if marker is None or marker.get("kind") != kind:
        what = "no zarr metadata" if not (path / "zarr.json").exists() and not (path / ".zgroup").exists() \
            else "a zarr store"
        raise NotOwned(path, f"a folder without lfgraph's marker ({MARKER}; {what}): not written by lfgraph; {HINT}")
    if kind == "files" and marker.get("state") == "writing":
        return
    listed = marker.get("files")
    listed = set(listed) if isinstance(listed, (list, dict)) else set()
    for rel in sorted(list_files(path)):
        if rel not in listed:
            raise NotOwned(path / rel, f"not written by lfgraph (not in {path.name}/{MARKER}); {HINT}")


def finish_files_folder(path: Path) -> None:
    """Record the side files a stage wrote in ``path``'s marker, each with its size and CRC-32C
    (:func:`lfgraph.store.sidefiles.files_manifest`, checked on reuse); remove ``path`` if it
    holds none."""
    files = files_manifest(path)
    if not files and not any(p.name != MARKER for p in path.iterdir()):
        (path / MARKER).unlink()
        path.rmdir()
        return
    write_marker(path, "files", files=files)


def check_plan_paths(tasks) -> None:
    """Check every node's store and side-file folder before a run writes anything.

    Raises
    ------
    NotOwned
        Naming every path lfgraph did not write (one per line), so a run touches nothing.
    """
    problems = []
    for task in tasks:
        paths = [(task.store, "store")] if getattr(task, "persist", True) else []  # never written: not checked
        for path, kind in paths + [(task.context.artifact_dir, "files")]:
            try:
                check_replaceable(path, kind)
            except NotOwned as exc:
                problems.append(exc)
    if problems:
        more = ""
        if len(problems) > 1:
            more = f" (and {len(problems) - 1} more: " + "; ".join(str(p.path) for p in problems[1:6]) + ")"
        raise NotOwned(problems[0].path, problems[0].reason + more)
