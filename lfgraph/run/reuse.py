"""Whether a node's store may be reused: complete with the node's fingerprint, every chunk's
checksum verified, no interrupted write of its side files pending, every side file the marker
of ``{node}.files`` records present with its size and CRC-32C (:mod:`lfgraph.store.sidefiles`)
(and, under ``--force``, written by a concurrent run since this run started)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from lfgraph.model import ATTR_SIDE_FILES
from lfgraph.store.integrity import StoreError, check_store
from lfgraph.store.replace import artifacts_pending
from lfgraph.store.sidefiles import verify_files
from lfgraph.store.stores import is_complete, written_at

#: Start of the ``detail`` of a node recomputed because its store failed verification.
CORRUPT_NOTE = "recomputed: its store failed verification: "
#: Start of the ``detail`` of a node recomputed because a side file is missing or changed.
SIDE_FILES_NOTE = "side files failed verification: "


def forced_since(force: bool | float) -> float | None:
    """``None`` without ``force``; else the time after which a store counts as this run's (the
    run's start, set by :func:`lfgraph.run.execute.run_plan`; now, for a task called with
    ``force=True``)."""
    if force is False or force is None:
        return None
    return time.time() if force is True else float(force)


def reusable(task, *, since: float | None = None) -> str | None:
    """``None`` when the store of ``task`` (a :class:`~lfgraph.plan.compile.NodeTask`) can be
    reused; else why not (see :func:`up_to_date`)."""
    return up_to_date(task.store, task.fingerprint, task.context.artifact_dir, since=since)


def up_to_date(store, fingerprint: str, artifact_dir, *, since: float | None = None) -> str | None:
    """``None`` when the store is complete with this fingerprint (written after ``since`` if
    given), every chunk's checksum verified, no side-file write pending and every recorded side
    file intact (:func:`lfgraph.store.sidefiles.verify_files`); else why not."""
    if not is_complete(store, fingerprint) or artifacts_pending(artifact_dir):
        return "not complete"
    if since is not None and written_at(store) < since:
        return "forced"
    try:
        check_store(store, chunks=True)
    except StoreError as exc:
        return CORRUPT_NOTE + str(exc)
    return side_files_note(artifact_dir, side_files_written(store))


def side_files_note(artifact_dir, written: int = 0) -> str | None:
    """``None`` when every side file recorded in ``artifact_dir``'s marker is intact (and the
    folder is there if ``written`` says the stage wrote files), else :data:`SIDE_FILES_NOTE`
    and which file is missing or changed."""
    problem = verify_files(artifact_dir, written)
    return None if problem is None else SIDE_FILES_NOTE + problem


def side_files_written(store) -> int:
    """How many side files the store's provenance says its stage wrote (0 when not recorded:
    a store of an older lfgraph, or not a local folder)."""
    try:
        attrs = json.loads((Path(store) / "zarr.json").read_text()).get("attributes") or {}
        return int(attrs.get(ATTR_SIDE_FILES) or 0)
    except (OSError, TypeError, ValueError, AttributeError):
        return 0


def say_recomputing(task, note: str | None) -> None:
    """Print one line on stderr when ``note`` says a side file is missing or changed."""
    if note and note.startswith(SIDE_FILES_NOTE):
        print(f"recomputing {task.node} of {task.capture}: {note[len(SIDE_FILES_NOTE):]}",
              file=sys.stderr, flush=True)
