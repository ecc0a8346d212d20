"""A plan as one Dask graph: a task per (capture, node), each running
:func:`lfgraph.run.node.execute_node` after the tasks of its inputs."""

from __future__ import annotations

import dask

from lfgraph.plan.compile import NodeTask, Plan
from lfgraph.run.node import execute_node
from lfgraph.run.outcomes import InMemory, NodeResult, result_of


def build_graph(plan: Plan, *, force: bool | float = False, fail_fast: bool = False,
                interrupt_file: str | None = None, work_keys: dict | None = None,
                only: list | None = None, done: dict | None = None, names: set | None = None) -> dict:
    """Return ``{(capture, node): dask.delayed}`` for the whole plan (one graph), or for the
    tasks ``only`` (in dependency order: one wave of :mod:`lfgraph.run.waves`), whose upstream
    tasks outside ``only`` have finished: ``done`` holds their :class:`NodeResult`.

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
    used: set[str] = set() if names is None else names  # the task keys taken (across waves too)
    done = done or {}
    todo = plan.tasks.items() if only is None else ((k, plan.tasks[k]) for k in only)

    def unique(base: str) -> str:
        key, n = base, 1
        while key in used:
            n += 1
            key = f"{base}-{n}"
        used.add(key)
        return key

    for (capture, node), task in todo:  # dependency order: upstream tasks come first
        # an in-memory upstream's result task too: so it runs before this one, and the dataset,
        # which both hold, is freed as soon as its readers are done (not when the run ends);
        # an upstream of an earlier wave is its result (its dataset, if not stored, is recomputed)
        deps = [feeds[k] if k in feeds else done[k] for k in task.upstream] + [
            delayed[k] for k in task.upstream if k in feeds and feeds[k] is not delayed[k]]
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
