"""A batch in waves: no graph of the whole batch, at most ``max_in_flight`` captures at a time.

A *unit* is every task of one capture (or of one group, ``_groups/NAME``). A unit is ready
once the units it reads from have finished — a group's unit after all its members', a
capture reading a group node after that group's. Each ready unit's tasks become a small Dask
graph (:func:`lfgraph.run.graph.build_graph` with the finished upstream results as plain
values) only when it is submitted:

* on dask.distributed, through ``Client.compute`` and ``distributed.as_completed``: a sliding
  window, a new unit submitted as soon as one finishes;
* on dask's local schedulers, one ``dask.compute`` per wave of up to ``max_in_flight`` ready
  units.

Each finished unit's results go to ``on_capture`` (``results.csv`` streams from there). After a
Ctrl-C no new unit is submitted; those not started are ``skipped`` (interrupted).
"""

from __future__ import annotations

import asyncio
import dataclasses
import os
from collections import deque
from dataclasses import dataclass
from typing import Callable

import dask

from lfgraph.plan.compile import Plan
from lfgraph.run.graph import build_graph
from lfgraph.run.outcomes import FAILED, INTERRUPTED, SKIPPED, NodeResult, skipped_reason

#: Units whose dask.distributed futures are kept until their retry counts are asked (one
#: scheduler round trip per this many units, not per unit).
RETRY_BATCH = 256


@dataclass(frozen=True)
class WaveOptions:
    """How the waves run: the bound, and what every node task is given."""

    max_in_flight: int
    force: bool | float = False
    fail_fast: bool = False
    interrupt_file: str | None = None
    on_capture: Callable[[str, list[NodeResult]], None] | None = None


def check_max_in_flight(value) -> None:
    """``ValueError`` naming the option unless ``value`` is ``None`` or a whole number ≥ 1."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise ValueError(f"--max-in-flight must be a whole number of captures ≥ 1, got {value!r}")


def default_max_in_flight(client) -> int:
    """Twice the cluster's worker threads (at least 2): every thread busy, the next unit queued."""
    return max(2, 2 * sum(client.nthreads().values()))


class _Units:
    """The plan's units, which wait for which, and the results gathered so far."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.keys: dict[str, list] = {}
        for key in plan.tasks:  # dependency order, so each unit's keys are too
            self.keys.setdefault(key[0], []).append(key)
        self.waits: dict[str, int] = {}
        self.readers: dict[str, list[str]] = {}
        for unit, keys in self.keys.items():
            needs = {u[0] for k in keys for u in plan.tasks[k].upstream if u[0] != unit}
            self.waits[unit] = len(needs)
            for need in needs:
                self.readers.setdefault(need, []).append(unit)
        self.ready = deque(u for u, n in self.waits.items() if n == 0)
        self.done: dict = {}

    def finish(self, unit: str, results: list[NodeResult], on_capture) -> None:
        """Record a unit's results and make ready the units that waited only for it."""
        self.done.update({(r.capture, r.node): r for r in results})
        if on_capture is not None:
            on_capture(unit, results)
        for reader in self.readers.get(unit, ()):
            self.waits[reader] -= 1
            if self.waits[reader] == 0:
                self.ready.append(reader)

    def interrupted(self, opts: WaveOptions) -> bool:
        return opts.interrupt_file is not None and os.path.exists(opts.interrupt_file)

    def results(self) -> list[NodeResult]:
        """Every node's result in plan order; a node never submitted is skipped (interrupted)."""
        out = []
        for key in self.plan.tasks:
            if key not in self.done:
                self.done[key] = NodeResult(key[0], key[1], SKIPPED, 0.0, "", INTERRUPTED)
            out.append(self.done[key])
        return out


def run_local_waves(plan: Plan, opts: WaveOptions, local: dict, *, bar, progress) -> list[NodeResult]:
    """dask's local schedulers: one ``dask.compute`` per wave of ≤ ``max_in_flight`` ready units.

    ``progress(bar, work_keys)`` is the context that feeds ``bar`` from dask's callbacks.
    """
    units, names = _Units(plan), set()
    while units.ready and not units.interrupted(opts):
        wave = [units.ready.popleft() for _ in range(min(opts.max_in_flight, len(units.ready)))]
        work_keys: dict = {}
        graph = build_graph(plan, force=opts.force, fail_fast=opts.fail_fast, interrupt_file=opts.interrupt_file,
                            work_keys=work_keys, only=[k for u in wave for k in units.keys[u]],
                            done=units.done, names=names)
        keys = list(graph)
        with progress(bar, work_keys):
            values = dask.compute(*[graph[k] for k in keys], **local)
        by_key = dict(zip(keys, values))
        for unit in wave:
            units.finish(unit, [by_key[k] for k in units.keys[unit]], opts.on_capture)
    return units.results()


def run_distributed_waves(plan: Plan, client, opts: WaveOptions, *, bar) -> list[NodeResult]:
    """dask.distributed: a sliding window of ≤ ``max_in_flight`` units through ``Client.compute``
    and ``as_completed``; each result fetched as it finishes (a worker dying later cannot take it
    along); a task lost (its worker died too often) is ``failed``, its dependents ``skipped``."""
    from distributed import as_completed

    units, names = _Units(plan), set()
    pending = as_completed(with_results=True, raise_errors=False)
    flight: dict[str, dict] = {}  # unit → {task key: NodeResult | exception}, filled as they finish
    owner: dict = {}  # future key → (unit, task key)
    kept: list = []  # (unit, futures) of finished units, until their retry counts are asked

    def submit() -> None:
        while units.ready and len(flight) < opts.max_in_flight and not units.interrupted(opts):
            unit = units.ready.popleft()
            graph = build_graph(plan, force=opts.force, fail_fast=opts.fail_fast,
                                interrupt_file=opts.interrupt_file, only=units.keys[unit],
                                done=units.done, names=names)
            futures = client.compute(list(graph.values()))
            flight[unit] = {}
            for key, future in zip(graph, futures):
                owner[future.key] = (unit, key, future)
                pending.add(future)

    submit()
    for future, value in pending:
        unit, key, _ = owner[future.key]
        if not isinstance(value, NodeResult):  # (type, exception, traceback) of a task lost or raising
            value = _error_of(future)
        if bar is not None:
            ok = isinstance(value, NodeResult)
            bar.finish(key, value.status if ok else "lost", value.seconds if ok else None)
        if not isinstance(value, NodeResult) and opts.fail_fast:
            raise value
        flight[unit][key] = value
        if len(flight[unit]) == len(units.keys[unit]):
            results = _resolve(plan, units, unit, flight.pop(unit))
            kept.append([owner.pop(f.key) for f in _futures_of(owner, unit)])
            units.finish(unit, results, opts.on_capture)
            if len(kept) >= RETRY_BATCH:
                _apply_retries(client, units, kept)
            submit()
    _apply_retries(client, units, kept)
    return units.results()


def _error_of(future) -> BaseException:
    """What a future that did not give a result raised (e.g. ``KilledWorker``)."""
    try:
        return future.exception() or RuntimeError(f"task {future.key} lost")
    except (Exception, asyncio.CancelledError) as exc:  # noqa: BLE001 - cancelled or gone: that is the error
        return exc


def _futures_of(owner: dict, unit: str) -> list:
    return [entry[2] for entry in owner.values() if entry[0] == unit]


def _resolve(plan: Plan, units: _Units, unit: str, values: dict) -> list[NodeResult]:
    """A finished unit's results in dependency order: a task that raised (lost) is ``failed``, or
    ``skipped`` when an upstream one failed or was skipped."""
    out: dict = {}
    for key in units.keys[unit]:
        value = values[key]
        if isinstance(value, NodeResult):
            out[key] = value
            continue
        ups = [out.get(u) or units.done.get(u) for u in plan.tasks[key].upstream]
        bad = [u for u in ups if u is not None and u.status in (FAILED, SKIPPED)]
        if bad:
            out[key] = NodeResult(key[0], key[1], SKIPPED, 0.0, "", skipped_reason(plan.tasks[key], bad))
        else:
            out[key] = NodeResult(key[0], key[1], FAILED, 0.0, "", f"{type(value).__name__}: {value}")
    return list(out.values())


def _apply_retries(client, units: _Units, kept: list) -> None:
    """Ask the scheduler how often each kept task's worker died (then let the futures go)."""
    from lfgraph.run.schedulers import lost_counts

    entries = [e for batch in kept for e in batch]
    kept.clear()
    if not entries:
        return
    retried = lost_counts(client, [future.key for _, _, future in entries])
    for _, key, future in entries:
        n = retried.get(str(future.key))
        if n and key in units.done:
            units.done[key] = dataclasses.replace(units.done[key], retries=n)
