"""Where a plan runs: the scheduler choices, the retry counts of a dask.distributed run,
dask's local schedulers with progress, and Ctrl-C handling (the waves: :mod:`lfgraph.run.waves`).

Used by :func:`lfgraph.run.execute.run_plan`; nothing here knows a stage.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import socket
import sys
import threading
import time
from typing import Callable, Iterator

from lfgraph.run.outcomes import NodeResult, result_of

#: Set when a second Ctrl-C asks to stop at once: the KeyboardInterrupt is then not a node's failure.
HARD_STOP = threading.Event()


@dataclasses.dataclass(frozen=True)
class ClusterOptions:
    """What a dask.distributed run may add (``lfgraph run --dashboard`` / ``--performance-report``).

    Attributes
    ----------
    dashboard : bool
        Serve the dask dashboard of a LocalCluster started here (on a free port).
    performance_report : path, optional
        Write dask's HTML performance report of the run there.
    on_client : callable, optional
        Called with the ``distributed.Client`` once it is connected (e.g. to print its dashboard).
    max_in_flight : int, optional
        Run the batch in waves (:mod:`lfgraph.run.waves`), at most this many captures (or groups)
        at a time, on any scheduler. Default: on dask.distributed twice the cluster's worker
        threads; on dask's local schedulers the whole batch as one graph.
    on_capture : callable, optional
        In waves, called with ``(capture, [NodeResult, ...])`` as each capture (or group) finishes.
    """

    dashboard: bool = False
    performance_report: str | os.PathLike | None = None
    on_client: Callable | None = None
    max_in_flight: int | None = None
    on_capture: Callable | None = None


SCHEDULERS = ("threads", "processes", "synchronous", "distributed")
ADDRESS_PREFIXES = ("tcp://", "tls://", "inproc://", "ucx://")


def check_scheduler(scheduler: str) -> None:
    """Raise ``ValueError`` naming the choices unless ``scheduler`` is one run_plan accepts."""
    if scheduler not in SCHEDULERS and not scheduler.startswith(ADDRESS_PREFIXES):
        raise ValueError(f"unknown scheduler {scheduler!r}: use threads, processes, synchronous, "
                         f"distributed or tcp://HOST:PORT")


@contextlib.contextmanager
def interruptible(workdir) -> Iterator[str | None]:
    """Catch SIGINT while the plan runs: the first one writes the interrupt file, the second
    raises ``KeyboardInterrupt`` at once. Yields the file's path (``None`` off the main thread,
    where no handler can be installed)."""
    if threading.current_thread() is not threading.main_thread():
        yield None
        return
    from pathlib import Path

    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    flag = workdir / f".lfgraph-interrupt~{socket.gethostname()}~{os.getpid()}~{time.time_ns()}"
    HARD_STOP.clear()

    def on_sigint(signum, frame):
        if flag.exists():
            HARD_STOP.set()
            raise KeyboardInterrupt
        flag.touch()
        sys.stderr.write("\ninterrupting: running nodes finish, no new node starts "
                         "(Ctrl-C again to stop at once)\n")

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield str(flag)
    finally:
        signal.signal(signal.SIGINT, previous)
        with contextlib.suppress(OSError):
            flag.unlink()


def lost_counts(client, keys: list) -> dict:
    """Per task key, how often the scheduler saw its worker die while it ran (``suspicious``)."""
    wanted = [str(k) for k in keys]

    def count(dask_scheduler, wanted=wanted):
        return {str(k): ts.suspicious for k, ts in dask_scheduler.tasks.items()
                if str(k) in set(wanted) and getattr(ts, "suspicious", 0)}

    try:
        counts = client.run_on_scheduler(count)
    except Exception:  # noqa: BLE001 - a report detail; never fail the run over it
        return {}
    return counts


@contextlib.contextmanager
def scheduler_context(scheduler: str, workers: int | None, *, dashboard: bool = False) -> Iterator:
    if scheduler.startswith(ADDRESS_PREFIXES):
        from distributed import Client

        with Client(scheduler) as client:
            yield client, None
    elif scheduler == "distributed":
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                          dashboard_address=":0" if dashboard else None) as cluster, Client(cluster) as client:
            yield client, None
    else:
        local = {"scheduler": scheduler}
        if workers and scheduler != "synchronous":
            local["num_workers"] = workers
        yield None, local


@contextlib.contextmanager
def local_progress(bar, names: dict) -> Iterator[None]:
    """Feed ``bar`` from dask's local scheduler: a task started / finished (``names``: key → task)."""
    if bar is None:
        yield
        return
    from dask.callbacks import Callback

    def pretask(key, dsk, state):
        if key in names:
            bar.begin(names[key])

    def posttask(key, result, dsk, state, worker_id):
        if key in names:
            result = result_of(result)
            ok = isinstance(result, NodeResult)
            bar.finish(names[key], result.status if ok else "done", result.seconds if ok else None)

    with Callback(pretask=pretask, posttask=posttask):
        yield
