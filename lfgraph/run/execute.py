"""Plan → one Dask graph over all captures × stages, run locally or on dask.distributed.

Each node is one task that opens its inputs' stores, runs the stage's pure function and writes
its own store. A failing node fails its capture's dependents (reported as ``skipped``) and
nothing else, unless ``fail_fast`` is set. Tasks carry only picklable data (the stage object,
validated params, paths): no plugin manager travels to workers.

Whatever a stage raises — ``BaseException`` included (``SystemExit(0)`` or a
``KeyboardInterrupt`` raised by a library) — fails that node only. A real Ctrl-C (SIGINT to the
process running :func:`run_plan`) is told apart by a signal handler: the first one writes an
*interrupt file* in the workdir that every not-yet-started node checks (so it reaches
``processes`` and dask.distributed workers too), running nodes finish and write their stores
atomically, the others are ``skipped`` with "interrupted"; a second Ctrl-C stops at once.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import threading
import time
import traceback
from typing import Iterator

import dask
import numpy as np
import xarray as xr

from lfgraph.core import progress
from lfgraph.plan.compile import NodeTask, Plan
from lfgraph.run.outcomes import (COMPUTED, FAILED, INTERRUPTED, REUSED, SKIPPED, InMemory, NodeFailed, NodeResult,
                              result_of, skipped_reason)
from lfgraph.model import (ATTR_CAPTURE, ATTR_CODE, ATTR_FINGERPRINT, ATTR_GROUP, ATTR_INPUTS, ATTR_MEMBERS,
                           ATTR_PARAMS, ATTR_SECONDS, ATTR_STAGE, ATTR_STAGE_VERSION)
from lfgraph.core.fingerprint import canonical_json
from lfgraph.store.integrity import StoreError, check_store
from lfgraph.core.locks import reading, writing
from lfgraph.store.ownership import check_plan_paths, check_replaceable, prepare_workdir
from lfgraph.store.stores import (artifacts_pending, is_complete, locate_corruption, open_input, recover_stale,
                           replacing_folder, write_store, written_at)

from lfgraph.run.schedulers import (ADDRESS_PREFIXES, SCHEDULERS, check_scheduler, interruptible, local_progress,  # noqa: F401
                                run_distributed, scheduler_context)
from lfgraph.run.schedulers import HARD_STOP as _HARD_STOP

def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}:{threading.current_thread().name}"


def execute_node(task: NodeTask, force: bool, fail_fast: bool, interrupt_file: str | None,
                 *upstream: NodeResult | InMemory) -> NodeResult | InMemory:
    """Compute (or reuse) one node's store; never raises unless ``fail_fast``.

    Everything happens under the node's write lock (:mod:`lfgraph.core.locks`): a second run on the
    same workdir waits, then reuses what the first wrote (with ``force`` too). A node is reused
    when its store is complete with the same fingerprint, every chunk's checksum verifies and
    no interrupted write of its side files is pending; a store that fails verification is
    recomputed (said in the result's ``detail``). It is computed with read locks on its inputs
    (each checked, every chunk read verified: :func:`lfgraph.store.stores.open_input`) and its
    artifact folder under
    :func:`lfgraph.store.stores.replacing_folder`, so a failure leaves the previous side files (and,
    by :func:`lfgraph.store.stores.write_store`, the previous store) as they were; paths lfgraph did
    not write fail the node (:class:`lfgraph.store.ownership.NotOwned`) untouched.

    A node that is not persisted (``task.persist`` false) returns an :class:`InMemory` instead
    (see :func:`_execute_in_memory`); its dependents receive that, and read its output from it
    rather than from a store.
    """
    memory = {u.store: u.data for u in upstream if isinstance(u, InMemory)}
    held = {(u.result.capture, u.result.node) for u in upstream if isinstance(u, InMemory)}
    # an in-memory upstream also arrives as its result (see build_graph): count it once
    upstream = tuple(u.result if isinstance(u, InMemory) else u for u in upstream
                     if isinstance(u, InMemory) or (u.capture, u.node) not in held)
    if not task.persist:
        out = _execute_in_memory(task, force, fail_fast, interrupt_file, memory, *upstream)
        return out if isinstance(out, InMemory) else InMemory(out, str(task.store))
    start = time.perf_counter()
    worker = _worker_name()
    blocked = _blocked(task, fail_fast, interrupt_file, worker, upstream)
    if blocked is not None:
        return blocked
    try:
        since = _forced_since(force)
        note = None
        if since is None:  # reuse needs only a shared lock: other runs' readers do not block it
            with reading([task.store], on_wait=lambda: _say_waiting(task)):
                note = _reusable(task)
            if note is None:
                return NodeResult(task.capture, task.node, REUSED, time.perf_counter() - start, worker)
        with writing(task.store, on_wait=lambda: _say_waiting(task)):
            recover_stale(task.store)
            # decided again under the write lock: another run may have written it meanwhile
            # (with --force, a store written since this run started is that run's fresh result)
            again = _reusable(task, since=since)
            if again is None:
                return NodeResult(task.capture, task.node, REUSED, time.perf_counter() - start, worker)
            note = note if since is None else again
            check_replaceable(task.store, "store")
            check_replaceable(task.context.artifact_dir, "files")
            with _computing(task, memory, force) as out:
                write_store(out, task.store, provenance=_provenance(task, time.perf_counter() - start))
    except BaseException as exc:  # noqa: BLE001 - SystemExit(0) from a stage is a failure too
        if _HARD_STOP.is_set() and isinstance(exc, KeyboardInterrupt):
            raise  # the user's second Ctrl-C (synchronous scheduler): stop the run
        message = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        if fail_fast:
            raise NodeFailed(f"{task.capture}/{task.node}: {message}") from exc
        return NodeResult(task.capture, task.node, FAILED, time.perf_counter() - start, worker,
                          message, traceback.format_exc())
    detail = note if note and note.startswith(CORRUPT_NOTE) else ""
    return NodeResult(task.capture, task.node, COMPUTED, time.perf_counter() - start, worker, detail=detail)


@contextlib.contextmanager
def _computing(task: NodeTask, memory: dict, force) -> Iterator[xr.Dataset]:
    """Run the node's stage on its inputs and yield its output, under read locks on the stored
    inputs and with its side-file folder under :func:`lfgraph.store.stores.replacing_folder`.

    An input of a node that is not persisted comes from ``memory`` (store path → dataset), or
    — when that node ran but was not needed then (its readers were up to date; a concurrent
    run changed one since) — is computed here.
    """
    stored = _stored_inputs(task)
    with reading(stored), replacing_folder(task.context.artifact_dir):
        def get(path):
            key = str(path)
            if key in task.transient:
                data = memory.get(key)
                if data is None:  # not computed upstream: do it now
                    data = _in_memory_output(task.transient[key], {}, force)
                return _handed_on(data)
            return open_input(path)

        inputs = {name: ({m: get(p) for m, p in path.items()} if isinstance(path, dict) else get(path))
                  for name, path in task.input_stores.items()}
        try:  # every chunk read is checksummed by its codec; a mismatch is named
            with progress.task(task.capture, task.node):  # the stage may progress.report() its steps
                out = task.stage.run(inputs, task.params, task.context)
            if not isinstance(out, xr.Dataset):
                raise TypeError(f"stage {task.stage.id!r} returned {type(out).__name__}, not an xarray.Dataset")
            yield out
        except ValueError as exc:
            corrupt = locate_corruption(exc, stored)
            if corrupt is None:
                raise
            raise corrupt from exc


def _in_memory_output(task: NodeTask, memory: dict, force) -> xr.Dataset:
    """Compute a not-persisted node's output, loaded (nothing left to read from its inputs'
    stores once their read locks are released), with the provenance attrs a store would give."""
    start = time.perf_counter()
    with _computing(task, memory, force) as out:
        out = out.load()
    attrs = {k: v for k, v in out.attrs.items() if not k.startswith("lfgraph:")}
    out.attrs = {**attrs, **_provenance(task, time.perf_counter() - start)}
    return out


def _handed_on(ds: xr.Dataset) -> xr.Dataset:
    """A view of an in-memory output for one reader: its arrays are read-only, so a stage that
    would modify its input in place (and so another reader's) fails instead."""
    ds = ds.copy(deep=False)
    for name, var in ds.variables.items():
        if name in ds.indexes or not isinstance(var.data, np.ndarray):
            continue
        view = var.data.view()
        view.flags.writeable = False
        var.data = view
    return ds


def _blocked(task: NodeTask, fail_fast: bool, interrupt_file: str | None, worker: str,
             upstream: tuple[NodeResult, ...]) -> NodeResult | None:
    """The result of a node that must not run — the run was interrupted, an upstream node failed
    or was skipped, or the node's configuration is in error — else ``None``."""
    if interrupt_file is not None and os.path.exists(interrupt_file):
        return NodeResult(task.capture, task.node, SKIPPED, 0.0, worker, INTERRUPTED)
    bad = [u for u in upstream if u.status in (FAILED, SKIPPED)]
    if bad:
        return NodeResult(task.capture, task.node, SKIPPED, 0.0, worker, skipped_reason(task, bad))
    if task.error:
        if fail_fast:
            raise NodeFailed(f"{task.capture}/{task.node}: {task.error}")
        return NodeResult(task.capture, task.node, FAILED, 0.0, worker, task.error)
    return None


def _execute_in_memory(task: NodeTask, force, fail_fast: bool, interrupt_file: str | None, memory: dict,
                       *upstream: NodeResult) -> NodeResult | InMemory:
    """A node that is not persisted: computed only when a stored node reading it is not up to
    date (or with ``force``), its output handed on in memory; never stored."""
    start = time.perf_counter()
    worker = _worker_name()
    blocked = _blocked(task, fail_fast, interrupt_file, worker, upstream)
    if blocked is not None:
        return blocked
    try:
        since = _forced_since(force)
        if since is None and all(_up_to_date(c.store, c.fingerprint, c.artifact_dir) is None
                                 for c in task.consumers):
            return NodeResult(task.capture, task.node, REUSED, time.perf_counter() - start, worker,
                              detail=NOT_NEEDED)
        check_replaceable(task.context.artifact_dir, "files")
        out = _in_memory_output(task, memory, force)
        table, lines = _figures(task, out)
    except BaseException as exc:  # noqa: BLE001 - SystemExit(0) from a stage is a failure too
        if _HARD_STOP.is_set() and isinstance(exc, KeyboardInterrupt):
            raise
        message = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        if fail_fast:
            raise NodeFailed(f"{task.capture}/{task.node}: {message}") from exc
        return NodeResult(task.capture, task.node, FAILED, time.perf_counter() - start, worker,
                          message, traceback.format_exc())
    result = NodeResult(task.capture, task.node, COMPUTED, time.perf_counter() - start, worker,
                        table=table, lines=lines)
    return InMemory(result, str(task.store), out)


#: ``detail`` of a node that is not persisted and was not computed: every stored node reading it
#: was up to date (it counts as reused).
NOT_NEEDED = "not persisted; not computed: the nodes reading it are up to date"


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


def _stored_inputs(task: NodeTask) -> list:
    """The input stores a node reads from disk (not those of nodes that are not persisted)."""
    return [p for p in _input_paths(task) if str(p) not in task.transient]


def _input_paths(task: NodeTask) -> list:
    """Every input store of a node (a group input's member stores included)."""
    paths = []
    for path in task.input_stores.values():
        paths += list(path.values()) if isinstance(path, dict) else [path]
    return paths


CORRUPT_NOTE = "recomputed: its store failed verification: "


def _forced_since(force: bool | float) -> float | None:
    """``None`` without ``force``; else the time after which a store counts as this run's (the
    run's start, set by :func:`run_plan`; now, for a task called with ``force=True``)."""
    if force is False or force is None:
        return None
    return time.time() if force is True else float(force)


def _reusable(task: NodeTask, *, since: float | None = None) -> str | None:
    """``None`` when the node's store can be reused (complete, same fingerprint, written after
    ``since`` if given, every chunk's checksum verified, no side-file write pending); else why not."""
    return _up_to_date(task.store, task.fingerprint, task.context.artifact_dir, since=since)


def _up_to_date(store, fingerprint: str, artifact_dir, *, since: float | None = None) -> str | None:
    """``None`` when the store is complete with this fingerprint (written after ``since`` if
    given), every chunk's checksum verified and no side-file write pending; else why not."""
    if not is_complete(store, fingerprint) or artifacts_pending(artifact_dir):
        return "not complete"
    if since is not None and written_at(store) < since:
        return "forced"
    try:
        check_store(store, chunks=True)
    except StoreError as exc:
        return CORRUPT_NOTE + str(exc)
    return None


def _say_waiting(task: NodeTask) -> None:
    print(f"{task.capture}/{task.node}: waiting for another lfgraph run writing {task.store}",
          file=sys.stderr, flush=True)


def _provenance(task: NodeTask, seconds: float) -> dict:
    extra = {ATTR_GROUP: task.context.group, ATTR_MEMBERS: list(task.context.members)} if task.context.group else {}
    return {
        **extra,
        ATTR_STAGE: task.stage.id,
        ATTR_STAGE_VERSION: task.stage.version,
        ATTR_CODE: dict(task.code),
        ATTR_PARAMS: canonical_json(task.params.model_dump(mode="json")),
        ATTR_FINGERPRINT: task.fingerprint,
        ATTR_INPUTS: {name: {"node": node, "store": _store_text(task.input_stores[name], task.transient)}
                      for name, node in task.inputs.items()},
        ATTR_CAPTURE: task.capture,
        ATTR_SECONDS: round(seconds, 4),
    }


def _store_text(store, transient=()) -> str | dict[str, str] | None:
    """An input's store path for the provenance; ``None`` for a node that is not persisted."""
    if isinstance(store, dict):
        return {m: _store_text(p, transient) for m, p in store.items()}
    return None if str(store) in transient else str(store)


def build_graph(plan: Plan, *, force: bool | float = False, fail_fast: bool = False,
                interrupt_file: str | None = None, work_keys: dict | None = None) -> dict:
    """Return ``{(capture, node): dask.delayed}`` for the whole plan: one graph.

    Task keys read ``node-capture``; names that would collide (``a-b`` × ``c`` and ``a`` ×
    ``b-c``) get a numeric suffix, so no task ever replaces another in the graph. A node that
    is not persisted is two tasks: ``node-capture-data`` computes its :class:`InMemory`, which
    its dependents take, and ``node-capture`` (the one returned) picks out its small
    :class:`NodeResult` — so collecting the results never moves a dataset to the client. The
    dependents take the result task as well, which orders it before them: dask then frees the
    dataset once its dependents have run (else the result task, a leaf, may run last). ``work_keys`` (if given) is filled
    with ``{dask key of the task doing the node's work: (capture, node)}``.
    """
    delayed: dict = {}
    feeds: dict = {}  # what dependents take: the InMemory task of a node that is not persisted
    used: set[str] = set()

    def unique(base: str) -> str:
        key, n = base, 1
        while key in used:
            n += 1
            key = f"{base}-{n}"
        used.add(key)
        return key

    for (capture, node), task in plan.tasks.items():  # dependency order: upstream tasks come first
        # an in-memory upstream's result task too: so it runs before this one, and the dataset,
        # which both hold, is freed as soon as its readers are done (not when the run ends)
        deps = [feeds[k] for k in task.upstream] + [delayed[k] for k in task.upstream if feeds[k] is not delayed[k]]
        key = unique(f"{node}-{capture}")
        sealed = _Sealed(task)
        if task.persist:
            delayed[(capture, node)] = feeds[(capture, node)] = dask.delayed(_execute_sealed, pure=False)(
                sealed, force, fail_fast, interrupt_file, *deps, dask_key_name=key)
            work = key
        else:
            work = unique(f"{key}-data")
            feeds[(capture, node)] = dask.delayed(_execute_sealed, pure=False)(
                sealed, force, fail_fast, interrupt_file, *deps, dask_key_name=work)
            delayed[(capture, node)] = dask.delayed(result_of, pure=False)(feeds[(capture, node)],
                                                                             dask_key_name=key)
        if work_keys is not None:
            work_keys[work] = (capture, node)
    return delayed


class _Sealed:
    """A task dask must not look inside: ``dask.delayed`` walks every argument (dataclass
    fields, the capture's metadata …) for collections, which made building the graph of 1000
    captures take tens of seconds; a sealed task is passed through as one opaque object."""

    __slots__ = ("task",)

    def __init__(self, task: NodeTask):
        self.task = task


def _execute_sealed(sealed: _Sealed, force: bool, fail_fast: bool, interrupt_file: str | None,
                    *upstream: NodeResult | InMemory) -> NodeResult | InMemory:
    return execute_node(sealed.task, force, fail_fast, interrupt_file, *upstream)


def run_plan(plan: Plan, *, scheduler: str = "threads", workers: int | None = None,
             force: bool = False, fail_fast: bool = False, progress: bool | None = None,
             dashboard: bool = False, performance_report: str | os.PathLike | None = None,
             on_client=None,
             claim_workdir: bool = False) -> list[NodeResult]:
    """Execute the plan and return one :class:`NodeResult` per node.

    Parameters
    ----------
    scheduler : str
        ``threads`` (default), ``processes``, ``synchronous``, ``distributed`` (a new
        LocalCluster) or a scheduler address ``tcp://HOST:PORT``.
    workers : int, optional
        Worker count (local pools or the LocalCluster; ``workers`` alone implies a LocalCluster).
    progress : bool, optional
        Report progress on stderr (:mod:`lfgraph.core.progress`): ``None`` (default) draws a status
        line naming the running stages and captures on a terminal and prints plain lines
        otherwise; ``False`` is silent.
    dashboard : bool
        Serve the dask dashboard of a LocalCluster started here (on a free port).
    performance_report : path, optional
        Write dask's HTML performance report of the run there (dask.distributed runs only).
    on_client : callable, optional
        Called with the ``distributed.Client`` once it is connected (e.g. to print its dashboard).
    claim_workdir : bool, keyword-only
        Accept a non-empty workdir without lfgraph's marker (see
        :func:`lfgraph.store.ownership.prepare_workdir`).

    Before anything runs, the workdir is checked and marked and every node's store and side-file
    folder is checked to be lfgraph's (:class:`lfgraph.store.ownership.NotOwned` /
    :class:`lfgraph.store.ownership.WorkdirRefused` otherwise, nothing touched).

    On dask.distributed, a node whose task is lost (e.g. its worker died) is ``failed`` and its
    dependents ``skipped``; the other captures carry on.
    """
    check_scheduler(scheduler)
    prepare_workdir(plan.workdir, claim=claim_workdir)
    check_plan_paths(plan.tasks.values())
    with interruptible(plan.workdir) as interrupt_file:
        # --force: recompute every store not written since this run started (by a concurrent run)
        work_keys: dict = {}
        graph = build_graph(plan, force=time.time() if force else False, fail_fast=fail_fast,
                            interrupt_file=interrupt_file, work_keys=work_keys)
        keys = list(graph)
        with scheduler_context(scheduler, workers, dashboard=dashboard) as (client, local):
            if client is None and performance_report is not None:
                raise ValueError("a performance report needs a dask.distributed run "
                                 "(--workers N, --scheduler distributed or a scheduler address)")
            board = progress_board(len(keys)) if progress is not False else contextlib.nullcontext()
            with board as bar:
                if client is not None:
                    if on_client is not None:
                        on_client(client)
                    report = contextlib.nullcontext()
                    if performance_report is not None:
                        from distributed import performance_report as dask_report

                        report = dask_report(filename=os.fspath(performance_report))
                    with report:
                        return run_distributed(plan, client, graph, keys, bar=bar, fail_fast=fail_fast)
                with local_progress(bar, work_keys):
                    values = dask.compute(*[graph[k] for k in keys], **local)
        return list(values)


def progress_board(total: int) -> progress.Progress:
    """The run's display on stderr: a status line on a terminal, plain lines otherwise."""
    return progress.Progress(total)
