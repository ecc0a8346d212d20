"""The run: a plan's Dask graph (:mod:`lfgraph.run.graph`) computed locally — the whole batch
as one graph, or in waves — or on dask.distributed in waves of a bounded number of captures
(:mod:`lfgraph.run.waves`), with the workdir checked first, progress on stderr and Ctrl-C handled.

Each node is one task that opens its inputs' stores, runs the stage's pure function and writes
its own store (:mod:`lfgraph.run.node`). A failing node fails its capture's dependents (reported
as ``skipped``) and nothing else, unless ``fail_fast`` is set. Tasks carry only picklable data
(the stage object, validated params, paths): no plugin manager travels to workers.

A real Ctrl-C (SIGINT to the process running :func:`run_plan`) is told apart from a
``KeyboardInterrupt`` a stage raises by a signal handler (:func:`lfgraph.run.schedulers.interruptible`):
the first one writes an *interrupt file* in the workdir that every not-yet-started node checks
(so it reaches ``processes`` and dask.distributed workers too), running nodes finish and write
their stores atomically, the others are ``skipped`` with "interrupted"; a second Ctrl-C stops
at once.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time

import dask

from lfgraph.core import progress as progress_display
from lfgraph.plan.compile import Plan
from lfgraph.run.graph import build_graph
from lfgraph.run.outcomes import NodeResult
from lfgraph.run.schedulers import ClusterOptions, check_scheduler, interruptible, local_progress, scheduler_context
from lfgraph.run.waves import (WaveOptions, check_max_in_flight, default_max_in_flight, run_distributed_waves,
                               run_local_waves)
from lfgraph.run.remote import is_remote, prepare_remote_run
from lfgraph.store.ownership import check_plan_paths, prepare_workdir


def run_plan(plan: Plan, *, scheduler: str = "threads", workers: int | None = None,
             force: bool = False, fail_fast: bool = False, progress: bool | None = None,
             cluster: ClusterOptions = ClusterOptions(), claim_workdir: bool = False) -> list[NodeResult]:
    """Execute the plan and return one :class:`~lfgraph.run.outcomes.NodeResult` per node.

    Parameters
    ----------
    scheduler : str
        ``threads`` (default), ``processes``, ``synchronous``, ``distributed`` (a new
        LocalCluster) or a scheduler address ``tcp://HOST:PORT``.
    workers : int, optional
        Worker count (local pools or the LocalCluster; ``workers`` alone implies a LocalCluster).
    force : bool
        Recompute every store not written since this run started (by a concurrent run).
    fail_fast : bool
        Stop at the first failing node (:class:`~lfgraph.run.outcomes.NodeFailed`).
    progress : bool, optional
        Report progress on stderr (:mod:`lfgraph.core.progress`): ``None`` (default) draws a status
        line naming the running stages and captures on a terminal and prints plain lines
        otherwise; ``False`` is silent.
    cluster : ClusterOptions
        The dask dashboard, a performance report and a callback given the ``distributed.Client``
        (dask.distributed runs only).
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
    check_max_in_flight(cluster.max_in_flight)
    if is_remote(plan.workdir):  # object storage: lfgraph.run.remote
        flag_dir = prepare_remote_run(plan, claim=claim_workdir)
    else:
        prepare_workdir(plan.workdir, claim=claim_workdir)
        check_plan_paths(plan.tasks.values())
        flag_dir = plan.workdir
    with interruptible(flag_dir) as interrupt_file:
        # --force: recompute every store not written since this run started (by a concurrent run)
        opts = WaveOptions(cluster.max_in_flight or 0, force=time.time() if force else False, fail_fast=fail_fast,
                           interrupt_file=interrupt_file, on_capture=cluster.on_capture)
        with scheduler_context(scheduler, workers, dashboard=cluster.dashboard) as (client, local):
            if client is None and cluster.performance_report is not None:
                raise ValueError("a performance report needs a dask.distributed run "
                                 "(--workers N, --scheduler distributed or a scheduler address)")
            board = progress_display.Progress(len(plan.tasks)) if progress is not False else contextlib.nullcontext()
            with board as bar:
                if client is not None:
                    if not opts.max_in_flight:
                        opts = dataclasses.replace(opts, max_in_flight=default_max_in_flight(client))
                    return _run_on_client(plan, client, opts, bar=bar, cluster=cluster)
                if opts.max_in_flight:
                    return run_local_waves(plan, opts, local, bar=bar, progress=local_progress)
                work_keys: dict = {}  # the whole batch as one graph: today's local fast path
                graph = build_graph(plan, force=opts.force, fail_fast=fail_fast, interrupt_file=interrupt_file,
                                    work_keys=work_keys)
                keys = list(graph)
                with local_progress(bar, work_keys):
                    values = dask.compute(*[graph[k] for k in keys], **local)
        return list(values)


def _run_on_client(plan: Plan, client, opts: WaveOptions, *, bar, cluster: ClusterOptions) -> list[NodeResult]:
    """The dask.distributed run in waves, inside dask's performance report when one is asked for."""
    if cluster.on_client is not None:
        cluster.on_client(client)
    report = contextlib.nullcontext()
    if cluster.performance_report is not None:
        from distributed import performance_report as dask_report

        report = dask_report(filename=os.fspath(cluster.performance_report))
    with report:
        return run_distributed_waves(plan, client, opts, bar=bar)
