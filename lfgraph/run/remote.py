"""Running a plan whose workdir is on object storage (``s3://…``, ``memory://…``).

A node on object storage is computed as on disk — its inputs opened (checked: marker,
manifest, allow-list), the stage's pure function run, its store written — but through
:mod:`lfgraph.store.remote` (zarr's ``FsspecStore``, the marker object last), under the
node's **lease** (:mod:`lfgraph.store.lease`: a lease object created with ``If-None-Match: *``,
renewed while the node runs, taken over only when released or stale): a second run on the
same prefix waits, then reuses what the first wrote. A node is reused when its store is
complete with the same fingerprint, every chunk's checksum verifies and every side file is as
recorded (:func:`lfgraph.store.remote_workdir.verify_remote_files`). Side files are written by
the stage into a local scratch folder and uploaded to ``{capture}/{node}.files/`` *before* the
store is committed. Each input store's ``write_id`` is read when it is opened and again before
the node's store is committed: an input rewritten meanwhile by another run (``--force``) fails
the node instead of committing a store computed from a mix.

The stages' cache (the lenslet-grid database) is a local folder of this machine
(:func:`local_cache`), a cache and nothing else (its entries are keyed by the white image's
content).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import shutil
import sys
import tempfile
from pathlib import Path

import xarray as xr

from lfgraph.core.profiling import timed
from lfgraph.model import ATTR_SIDE_FILES
from lfgraph.run.compute import handed_on, provenance, run_stage
from lfgraph.run.outcomes import COMPUTED, REUSED, Attempt, NodeResult
from lfgraph.run.reuse import SIDE_FILES_NOTE, forced_since, say_recomputing
from lfgraph.store.conditional import supports_conditional
from lfgraph.store.integrity import StoreError
from lfgraph.store.lease import holding
from lfgraph.store.objectfs import RemoteLocation, connect, remote_errors
from lfgraph.store.remote import check_remote_store, complete_store, open_remote_store, read_remote_marker, \
    write_remote_store
from lfgraph.store.remote_workdir import check_remote_plan_paths, prepare_remote_workdir, upload_files, \
    verify_remote_files

#: Printed on stderr when a run on a protocol without conditional writes starts (gs://, az:// …).
NO_LOCKS_NOTE = ("note: {url}: {protocol}:// has no conditional writes in lfgraph: no per-node leases there — "
                 "concurrent lfgraph runs on one prefix are unsupported (docs/guide/object-storage.md)")


def is_remote(path) -> bool:
    """True for a location on object storage (a :class:`RemoteLocation`)."""
    return isinstance(path, RemoteLocation)


def prepare_remote_run(plan, *, claim: bool = False) -> Path:
    """Check and mark the workdir and every node's prefixes before anything is written; return the
    local folder of the run's interrupt file.

    Raises
    ------
    lfgraph.store.integrity.StoreError
        The workdir cannot be reached or used (naming the URL) or a node's prefix is not lfgraph's.
    """
    with remote_errors(plan.workdir.url):
        prepare_remote_workdir(plan.workdir, claim=claim)
        check_remote_plan_paths(plan.tasks.values())
        fs = connect(plan.workdir, check=False)
    if not supports_conditional(fs):
        print(NO_LOCKS_NOTE.format(url=plan.workdir.url, protocol=plan.workdir.protocol), file=sys.stderr,
              flush=True)
    return Path(tempfile.gettempdir())


def local_cache(location: RemoteLocation) -> Path:
    """This machine's cache folder for the stages of a workdir on object storage: one folder per
    workdir cache URL (``{workdir}/.lfgraph-cache``, every node of the workdir shares it), under
    ``$TMPDIR``. Its entries are keyed by content (the lenslet-grid database: the white image's
    sha256, the estimation parameters and the estimator's code), so a local folder can only ever
    serve the entry the stage would compute; its ``fcntl`` locks work, being local."""
    digest = hashlib.sha256(location.url.encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"lfgraph-cache-{digest}"


def _say_waiting(task) -> None:
    print(f"{task.capture}/{task.node}: waiting for another lfgraph run writing {task.store}",
          file=sys.stderr, flush=True)


def _say_takeover(task, why: str) -> None:
    print(f"{task.capture}/{task.node}: taking over the stale lease of {task.store} ({why})",
          file=sys.stderr, flush=True)


@contextlib.contextmanager
def _node_lease(task):
    """The node's lease for the block (a no-op guard where the protocol has no conditional writes)."""
    fs = connect(task.store, check=False)
    if not supports_conditional(fs):
        yield None
        return
    with holding(fs, task.store, on_wait=lambda: _say_waiting(task),
                 on_takeover=lambda why: _say_takeover(task, why)) as lease:
        yield lease


def stored_remote(task, force, now: Attempt, memory: dict | None = None) -> NodeResult:
    """Compute (or reuse) one node whose store is on object storage (the work of an attempt:
    whatever it raises, :func:`lfgraph.run.node.attempt` makes the node's failure)."""
    since = forced_since(force)
    with remote_errors(task.store.url):
        if since is None and _why_not_reusable(task) is None:
            return now.result(REUSED)
        with _node_lease(task) as lease:
            note = _why_not_reusable(task, since)  # again under the lease: another run may have written it
            if note is None:
                return now.result(REUSED)
            say_recomputing(task, note)
            _compute(task, now, memory or {}, force, lease)
    return now.result(COMPUTED, detail=note if note.startswith(SIDE_FILES_NOTE) else "")


def _compute(task, now: Attempt, memory: dict, force, lease) -> None:
    """Run the stage, upload its side files, commit its store (inputs unchanged, lease held)."""
    scratch = Path(tempfile.mkdtemp(prefix="lfgraph-node-"))
    try:
        files = scratch / f"{task.node}.files"
        ctx = dataclasses.replace(task.context, artifact_dir=files, cache_dir=local_cache(task.context.cache_dir))
        staged = dataclasses.replace(task, context=ctx)  # side files counted in the local scratch
        out, seen = _run_stage(staged, memory, force)
        _check_inputs_unchanged(seen)
        if lease is not None:
            lease.check()
        with timed("write"):
            if files.is_dir():  # side files before the store: a committed store has its files
                upload_files(files, task.context.artifact_dir)
            write_remote_store(out, task.store, provenance=provenance(staged, now.seconds()), guard=lease)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _run_stage(task, memory: dict, force) -> tuple[xr.Dataset, dict[RemoteLocation, str | None]]:
    """The stage's output on its inputs, and the ``write_id`` of every stored input opened."""
    seen: dict[RemoteLocation, str | None] = {}

    def get(path):
        key = str(path)
        if key in task.transient:
            data = memory.get(key)
            if data is None:  # not computed upstream (its readers were up to date then): do it now
                data = remote_in_memory_output(task.transient[key], {}, force)
            return handed_on(data)
        with timed("read"):  # opened; the chunks zarr reads later count in the stage's kernel time
            seen[path] = check_remote_store(path).get("write_id")
            return open_remote_store(path)

    inputs = {name: ({m: get(p) for m, p in path.items()} if isinstance(path, dict) else get(path))
              for name, path in task.input_stores.items()}
    out = run_stage(task, inputs, task.context)
    if not isinstance(out, xr.Dataset):
        raise TypeError(f"stage {task.stage.id!r} returned {type(out).__name__}, not an xarray.Dataset")
    return out, seen


def _check_inputs_unchanged(seen: dict) -> None:
    """Raise :class:`StoreError` naming an input store rewritten since the stage opened it."""
    for location, write_id in seen.items():
        marker = read_remote_marker(connect(location, check=False), location) or {}
        if marker.get("state") != "complete" or marker.get("write_id") != write_id:
            raise StoreError(location.url, "this input was rewritten by another lfgraph run while the node read "
                                           "it; nothing was committed (rerun)")


def remote_in_memory_output(task, memory: dict, force, attempt: Attempt | None = None) -> xr.Dataset:
    """A not-persisted node's output on object storage, loaded, with the provenance attrs a store
    would give; its side files (if the stage writes any) uploaded to its ``.files/`` prefix."""
    attempt = attempt or Attempt(task)
    scratch = Path(tempfile.mkdtemp(prefix="lfgraph-node-"))
    try:
        files = scratch / f"{task.node}.files"
        ctx = dataclasses.replace(task.context, artifact_dir=files, cache_dir=local_cache(task.context.cache_dir))
        staged = dataclasses.replace(task, context=ctx)
        with remote_errors(task.store.url):
            out, _ = _run_stage(staged, memory, force)
            with timed("kernel"):
                out = out.load()
            if files.is_dir():
                upload_files(files, task.context.artifact_dir)
        attrs = {k: v for k, v in out.attrs.items() if not k.startswith("lfgraph:")}
        out.attrs = {**attrs, **provenance(staged, attempt.seconds())}
        return out
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def remote_up_to_date(store: RemoteLocation, fingerprint: str, artifact_dir: RemoteLocation) -> str | None:
    """``None`` when the store on object storage can be reused (as :func:`lfgraph.run.reuse.up_to_date`)."""
    with remote_errors(store.url):
        return _up_to_date(store, fingerprint, artifact_dir)


def _why_not_reusable(task, since: float | None = None) -> str | None:
    return _up_to_date(task.store, task.fingerprint, task.context.artifact_dir, since)


def _up_to_date(store, fingerprint, artifact_dir, since: float | None = None) -> str | None:
    """Complete with its fingerprint, every chunk verified, side files as recorded (and, with
    ``--force``, written since this run started); else why not."""
    state = complete_store(store, fingerprint, chunks=True)
    if state is None:
        return "not complete"
    marker, attrs = state
    if since is not None and float(marker.get("written_at") or 0) < since:
        return "forced"
    try:
        written = int(attrs.get(ATTR_SIDE_FILES) or 0)
    except (TypeError, ValueError):
        written = 0
    problem = verify_remote_files(artifact_dir, written)
    return None if problem is None else SIDE_FILES_NOTE + problem
