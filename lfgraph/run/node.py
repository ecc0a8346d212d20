"""One node of a run: blocked, reused or computed, and whatever happens, its :class:`NodeResult`.

A node is reused when its store is complete with the same fingerprint, every chunk's checksum
verifies, no interrupted write of its side files is pending and every side file is as recorded
(:mod:`lfgraph.run.reuse`);
otherwise it is computed (:mod:`lfgraph.run.compute`) and its store written. Every node runs
inside :func:`attempt`, which times it and turns whatever it raises into its ``failed`` result.
"""

from __future__ import annotations

import os
import sys
import traceback
from typing import Callable

import xarray as xr

from lfgraph.core.locks import reading, writing
from lfgraph.core.profiling import clocking, timed
from lfgraph.plan.compile import NodeTask
from lfgraph.run.compute import computing, in_memory_output, provenance
from lfgraph.run.outcomes import (COMPUTED, FAILED, INTERRUPTED, REUSED, SKIPPED, Attempt, InMemory, NodeFailed,
                                  NodeResult, skipped_reason)
from lfgraph.run.remote import is_remote, remote_in_memory_output, remote_up_to_date, stored_remote
from lfgraph.run.reuse import (CORRUPT_NOTE, SIDE_FILES_NOTE, forced_since, reusable, say_recomputing,
                               side_files_note, up_to_date)
from lfgraph.run.schedulers import HARD_STOP
from lfgraph.store.ownership import check_replaceable
from lfgraph.store.replace import recover_stale
from lfgraph.store.stores import write_store

#: ``detail`` of a node that is not persisted and was not computed: every stored node reading it
#: was up to date (it counts as reused).
NOT_NEEDED = "not persisted; not computed: the nodes reading it are up to date"


def execute_node(task: NodeTask, force: bool, fail_fast: bool, interrupt_file: str | None,
                 *upstream: NodeResult | InMemory) -> NodeResult | InMemory:
    """Compute (or reuse) one node's store; never raises unless ``fail_fast``.

    Everything happens under the node's write lock (:mod:`lfgraph.core.locks`): a second run on
    the same workdir waits, then reuses what the first wrote (with ``force`` too). A store that
    fails verification is recomputed (said in the result's ``detail``). The node is computed with
    read locks on its inputs (each checked, every chunk read verified:
    :func:`lfgraph.store.stores.open_input`) and its artifact folder under
    :func:`lfgraph.store.replace.replacing_folder`, so a failure leaves the previous side files
    (and, by :func:`lfgraph.store.stores.write_store`, the previous store) as they were; paths
    lfgraph did not write fail the node (:class:`lfgraph.store.ownership.NotOwned`) untouched.

    A node that is not persisted (``task.persist`` false) returns an :class:`InMemory` instead
    (see :func:`_in_memory`); its dependents receive that, and read its output from it rather
    than from a store.
    """
    memory = {u.store: u.data for u in upstream if isinstance(u, InMemory)}
    held = {(u.result.capture, u.result.node) for u in upstream if isinstance(u, InMemory)}
    # an in-memory upstream also arrives as its result (see lfgraph.run.graph): count it once
    results = tuple(u.result if isinstance(u, InMemory) else u for u in upstream
                    if isinstance(u, InMemory) or (u.capture, u.node) not in held)
    if is_remote(task.store) and task.persist:  # a store on object storage: lfgraph.run.remote
        return attempt(task, fail_fast, interrupt_file, results, lambda now: stored_remote(task, force, now, memory))
    if not task.persist:
        out = attempt(task, fail_fast, interrupt_file, results, lambda now: _in_memory(task, force, memory, now))
        return out if isinstance(out, InMemory) else InMemory(out, str(task.store))
    return attempt(task, fail_fast, interrupt_file, results, lambda now: _stored(task, force, memory, now))


def attempt(task: NodeTask, fail_fast: bool, interrupt_file: str | None, upstream: tuple[NodeResult, ...],
            work: Callable[[Attempt], NodeResult | InMemory]) -> NodeResult | InMemory:
    """Run ``work`` for a node, timed from here, unless the node is blocked (:func:`_blocked`).

    Whatever ``work`` raises — ``BaseException`` included (``SystemExit(0)`` or a
    ``KeyboardInterrupt`` raised by a library) — becomes the node's ``failed`` result with the
    traceback as its detail (:class:`NodeFailed` with ``fail_fast``), except the user's second
    Ctrl-C, which stops the run.
    """
    now = Attempt(task)
    blocked = _blocked(task, now, fail_fast, interrupt_file, upstream)
    if blocked is not None:
        return blocked
    try:
        with clocking(now.clock):
            return work(now)
    except BaseException as exc:  # noqa: BLE001 - SystemExit(0) from a stage is a failure too
        if HARD_STOP.is_set() and isinstance(exc, KeyboardInterrupt):
            raise  # the user's second Ctrl-C (synchronous scheduler): stop the run
        message = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        if fail_fast:
            raise NodeFailed(f"{task.capture}/{task.node}: {message}") from exc
        return now.result(FAILED, message, traceback.format_exc())


def _blocked(task: NodeTask, now: Attempt, fail_fast: bool, interrupt_file: str | None,
             upstream: tuple[NodeResult, ...]) -> NodeResult | None:
    """The result of a node that must not run — the run was interrupted, an upstream node failed
    or was skipped, or the node's configuration is in error — else ``None``."""
    if interrupt_file is not None and os.path.exists(interrupt_file):
        return now.result(SKIPPED, INTERRUPTED, ran=False)
    bad = [u for u in upstream if u.status in (FAILED, SKIPPED)]
    if bad:
        return now.result(SKIPPED, skipped_reason(task, bad), ran=False)
    if task.error:
        if fail_fast:
            raise NodeFailed(f"{task.capture}/{task.node}: {task.error}")
        return now.result(FAILED, task.error, ran=False)
    return None


def _stored(task: NodeTask, force, memory: dict, now: Attempt) -> NodeResult:
    """A persisted node: reused when up to date, else computed and its store written."""
    since = forced_since(force)
    note = None
    if since is None:  # reuse needs only a shared lock: other runs' readers do not block it
        with reading([task.store], on_wait=lambda: _say_waiting(task)):
            note = reusable(task)
        if note is None:
            return now.result(REUSED)
    with writing(task.store, on_wait=lambda: _say_waiting(task)):
        recover_stale(task.store)
        # decided again under the write lock: another run may have written it meanwhile
        # (with --force, a store written since this run started is that run's fresh result)
        again = reusable(task, since=since)
        if again is None:
            return now.result(REUSED)
        note = note if since is None else again
        say_recomputing(task, note)
        check_replaceable(task.store, "store")
        check_replaceable(task.context.artifact_dir, "files")
        with computing(task, memory, force) as out, timed("write"):
            write_store(out, task.store, provenance=provenance(task, now.seconds()))
    return now.result(COMPUTED, detail=note if note and note.startswith((CORRUPT_NOTE, SIDE_FILES_NOTE)) else "")


def _in_memory(task: NodeTask, force, memory: dict, now: Attempt) -> NodeResult | InMemory:
    """A node that is not persisted: computed only when a stored node reading it is not up to
    date (or with ``force``), its output handed on in memory; never stored."""
    remote = is_remote(task.store)  # on object storage: lfgraph.run.remote
    current = remote_up_to_date if remote else up_to_date
    own = None if forced_since(force) is not None or remote else side_files_note(task.context.artifact_dir)
    if forced_since(force) is None and own is None and all(
            current(c.store, c.fingerprint, c.artifact_dir) is None for c in task.consumers):
        return now.result(REUSED, detail=NOT_NEEDED)
    say_recomputing(task, own)
    if remote:
        out = remote_in_memory_output(task, memory, force, now)
    else:
        check_replaceable(task.context.artifact_dir, "files")
        out = in_memory_output(task, memory, force, now)
    table, lines = _figures(task, out)
    return InMemory(now.result(COMPUTED, table=table, lines=lines), str(task.store), out)


def _figures(task: NodeTask, ds: xr.Dataset) -> tuple[dict | str, tuple[str, ...]]:
    """The stage's table and summary lines of an output that will not be stored."""
    try:
        table = task.stage.table(ds, task.context) or {}
    except Exception as exc:  # noqa: BLE001 - a table must never fail the node
        table = f"{task.node} table failed: {type(exc).__name__}: {exc}"
    try:
        lines = tuple(task.stage.summarize(ds, task.context) or ())
    except Exception as exc:  # noqa: BLE001
        lines = (f"(summary failed: {exc})",)
    return table, lines


def _say_waiting(task: NodeTask) -> None:
    print(f"{task.capture}/{task.node}: waiting for another lfgraph run writing {task.store}",
          file=sys.stderr, flush=True)
