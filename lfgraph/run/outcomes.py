"""What became of each node of a run: the four statuses and :class:`NodeResult`.

The vocabulary every part of a run speaks — the node execution that makes results, the
schedulers that collect them, ``results.csv`` and the summary that report them.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from lfgraph.core.profiling import NodeClock

if TYPE_CHECKING:
    import xarray as xr

COMPUTED, REUSED, FAILED, SKIPPED = "computed", "reused", "failed", "skipped"
#: Every status, in the order reports list them.
STATUSES = (COMPUTED, REUSED, FAILED, SKIPPED)
#: The statuses of a node whose output exists (its dependents may run).
SUCCEEDED = (COMPUTED, REUSED)

#: Error text of the nodes a Ctrl-C kept from starting.
INTERRUPTED = "interrupted (Ctrl-C) before it started"


@dataclass(frozen=True)
class NodeResult:
    """What happened to one node."""

    capture: str
    node: str
    status: str
    seconds: float
    worker: str
    error: str = ""
    detail: str = ""
    retries: int = 0  # times dask.distributed restarted it because its worker died
    #: a node that is not persisted has no store to read its figures from later: its
    #: :meth:`~lfgraph.Stage.table` (or why it failed, a ``str``) and summary lines travel here
    table: dict | str | None = None
    lines: tuple[str, ...] = ()
    #: the node's wall time split into ``kernel, read, write, other`` seconds
    #: (:mod:`lfgraph.core.profiling`); ``None`` for a node that did not run
    profile: dict[str, float] | None = None


@dataclass(frozen=True)
class InMemory:
    """What the task of a node that is not persisted (``persist: false``) hands to its
    dependents: its :class:`NodeResult` and, when it was computed, its output dataset (in
    memory, keyed by the store path it is never written to)."""

    result: NodeResult
    store: str
    data: xr.Dataset | None = None

    def __sizeof__(self) -> int:  # dask's memory accounting (sizeof falls back to this)
        return 1000 + (int(self.data.nbytes) if self.data is not None else 0)


class NodeFailed(RuntimeError):
    """Raised (with ``fail_fast``) when a node fails."""


class Attempt:
    """One attempt at a node on this worker: where and since when it runs. Every
    :class:`NodeResult` of a node that ran is made by :meth:`result`."""

    __slots__ = ("capture", "node", "worker", "start", "clock")

    def __init__(self, task):
        self.capture, self.node = task.capture, task.node
        self.worker = worker_name()
        self.start = time.perf_counter()
        #: where the time goes (:func:`lfgraph.core.profiling.clocking` makes it the node's)
        self.clock = NodeClock()

    def seconds(self) -> float:
        """Seconds since the attempt began."""
        return time.perf_counter() - self.start

    def result(self, status: str, error: str = "", detail: str = "", *, ran: bool = True, **figures) -> NodeResult:
        """The node's result: timed and its time split unless it did not run (``ran=False``:
        blocked, 0 s)."""
        seconds = self.seconds() if ran else 0.0
        return NodeResult(self.capture, self.node, status, seconds, self.worker, error, detail,
                          profile=self.clock.split(seconds) if ran else None, **figures)


def worker_name() -> str:
    """The dask.distributed worker's address, else ``host:pid:thread``."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}:{threading.current_thread().name}"


def result_of(value: NodeResult | InMemory) -> NodeResult:
    """The :class:`NodeResult` a node's task returned (itself, or inside its :class:`InMemory`)."""
    return value.result if isinstance(value, InMemory) else value


def skipped_reason(task, bad: list[NodeResult]) -> str:
    """``upstream 'decode' failed``; for a group node (``task.capture``), which members' nodes
    failed."""
    if all(u.capture == task.capture for u in bad):
        return f"upstream {bad[0].node!r} {bad[0].status}"
    shown = ", ".join(f"{u.capture}/{u.node} {u.status}" for u in bad[:5])
    return f"upstream {shown}" + (f" … ({len(bad)} in all)" if len(bad) > 5 else "")


def was_interrupted(results: list[NodeResult]) -> bool:
    """Whether a Ctrl-C kept some node of this run from starting."""
    return any(r.status == SKIPPED and r.error == INTERRUPTED for r in results)
