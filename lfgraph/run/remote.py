"""Running a plan whose workdir is on object storage (``s3://…``, ``memory://…``).

A node on object storage is computed as on disk — its inputs opened (checked: marker,
manifest, allow-list), the stage's pure function run, its store written — but through
:mod:`lfgraph.store.remote` (zarr's ``FsspecStore``, the marker object last). A node is
reused when its store is complete with the same fingerprint and every chunk's checksum
verifies. Side files are written by the stage into a local scratch folder and uploaded to
``{capture}/{node}.files/`` *before* the store is committed; the stages' cache (lenslet grids)
is a local folder of this machine (``$TMPDIR/lfgraph-cache-…``), a cache and nothing else.

Not done yet (said by :data:`NO_LOCKS_NOTE` at the start of every such run): per-node locks.
Concurrent runs on one prefix are unsupported; nodes that are not persisted
(``persist: false``) are refused before the run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import shutil
import sys
import tempfile
from pathlib import Path

import xarray as xr

from lfgraph.run.compute import provenance, run_stage
from lfgraph.run.outcomes import COMPUTED, REUSED, Attempt, NodeResult
from lfgraph.run.reuse import forced_since
from lfgraph.store.location import UnsupportedWorkdir
from lfgraph.store.objectfs import RemoteLocation, connect
from lfgraph.store.remote import check_remote_store, is_remote_complete, open_remote_store, write_remote_store
from lfgraph.store.remote_workdir import check_remote_plan_paths, prepare_remote_workdir, upload_files

#: Printed on stderr when a run on object storage starts: what is not there yet.
NO_LOCKS_NOTE = ("note: {url}: workdir on object storage: no per-node locks there yet — concurrent lfgraph runs on "
                 "one prefix are unsupported (docs/guide/object-storage.md)")


def is_remote(path) -> bool:
    """True for a location on object storage (a :class:`RemoteLocation`)."""
    return isinstance(path, RemoteLocation)


def prepare_remote_run(plan, *, claim: bool = False) -> Path:
    """Check and mark the workdir and every node's prefixes before anything is written; return the
    local folder of the run's interrupt file.

    Raises
    ------
    lfgraph.store.integrity.StoreError
        The workdir cannot be reached or used (naming the URL), a node's prefix is not
        lfgraph's, or a node is not persisted (not supported on object storage yet).
    """
    transient = [f"{t.capture}/{t.node}" for t in plan.tasks.values() if not t.persist]
    if transient:
        raise UnsupportedWorkdir(plan.workdir.url, f"nodes that are not persisted (persist: false: "
                                                   f"{', '.join(transient[:3])}) are not supported on object storage yet")
    prepare_remote_workdir(plan.workdir, claim=claim)
    check_remote_plan_paths(plan.tasks.values())
    print(NO_LOCKS_NOTE.format(url=plan.workdir.url), file=sys.stderr, flush=True)
    return Path(tempfile.gettempdir())


def local_cache(location: RemoteLocation) -> Path:
    """This machine's cache folder for the stages of a workdir on object storage."""
    digest = hashlib.sha256(location.url.encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"lfgraph-cache-{digest}"


def stored_remote(task, force, now: Attempt) -> NodeResult:
    """Compute (or reuse) one node whose store is on object storage (the work of an attempt:
    whatever it raises, :func:`lfgraph.run.node.attempt` makes the node's failure)."""
    if _reusable(task, forced_since(force)):
        return now.result(REUSED)
    scratch = Path(tempfile.mkdtemp(prefix="lfgraph-node-"))
    try:
        files = scratch / f"{task.node}.files"
        ctx = dataclasses.replace(task.context, artifact_dir=files, cache_dir=local_cache(task.store))
        inputs = {name: ({m: open_remote_store(p) for m, p in path.items()} if isinstance(path, dict)
                         else open_remote_store(path)) for name, path in task.input_stores.items()}
        out = run_stage(task, inputs, ctx)
        if not isinstance(out, xr.Dataset):
            raise TypeError(f"stage {task.stage.id!r} returned {type(out).__name__}, not an xarray.Dataset")
        if files.is_dir():  # side files before the store: a committed store has its files
            upload_files(files, task.context.artifact_dir)
        staged = dataclasses.replace(task, context=ctx)  # side files counted in the local scratch
        write_remote_store(out, task.store, provenance=provenance(staged, now.seconds()))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return now.result(COMPUTED)


def _reusable(task, since: float | None) -> bool:
    """The node's store is complete with its fingerprint, every chunk verified (and, with
    ``--force``, written since this run started)."""
    if not is_remote_complete(task.store, task.fingerprint, chunks=True):
        return False
    if since is None:
        return True
    marker = check_remote_store(task.store, fs=connect(task.store, check=False))
    return float(marker.get("written_at") or 0) >= since
