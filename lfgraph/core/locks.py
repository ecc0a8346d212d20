"""Per-node file locks, so concurrent runs on one workdir wait for or reuse each other's results.

Each store ``{node}.zarr`` has a lock file beside it, ``.{node}.zarr.lock`` (a
:class:`filelock.ReadWriteLock`: SQLite's reader/writer locking, released by the operating
system when its holder dies, so a lock is never stale). A node's task holds the **write** lock
while it decides reuse, tidies leftovers, runs the stage and writes its store and side files;
it holds **read** locks on its input stores while the stage reads them, so no other run
replaces an input under a reader. Read locks are taken after the node's own write lock and in
sorted order, and a write-lock holder only ever waits for locks of stores upstream of its own:
no cycle, no deadlock. Locks are re-entrant per thread. Lock files are left in place (removing
them would race with a waiter); they hold nothing.

Because a live writer always holds its node's write lock, whoever holds it knows that every
temporary of that node is a dead writer's: staleness is decided by the lock, not by a PID that
may be reused (a PID-1 container entrypoint, a restart).
"""

from __future__ import annotations

import contextlib
import threading
from pathlib import Path
from typing import Callable, Iterable, Iterator

from filelock import ReadWriteLock, Timeout

_local = threading.local()


def lock_path(store: Path) -> Path:
    """The lock file of a store: ``.{name}.lock`` beside it."""
    store = Path(store)
    return store.with_name(f".{store.name}.lock")


def _held() -> dict[str, str]:
    if not hasattr(_local, "held"):
        _local.held = {}
    return _local.held


def _lock(store: Path) -> tuple[str, ReadWriteLock]:
    path = lock_path(store)
    path.parent.mkdir(parents=True, exist_ok=True)
    return str(path), ReadWriteLock(str(path), is_singleton=False)


def _acquire(acquire: Callable[..., object], on_wait: Callable[[], None] | None) -> bool:
    """Take a lock with ``acquire`` (``acquire_read``/``acquire_write``); return whether it was waited for.

    ``on_wait`` is called once, before waiting, when the lock is held elsewhere.
    """
    try:
        acquire(blocking=False)
        return False
    except Timeout:
        if on_wait is not None:
            on_wait()
        acquire()
        return True


@contextlib.contextmanager
def _holding(key: str, lock: ReadWriteLock, mode: str) -> Iterator[None]:
    """Record ``lock`` as held by this thread in ``mode`` for the block, then release and close it."""
    _held()[key] = mode
    try:
        yield
    finally:
        del _held()[key]
        lock.release()
        lock.close()


@contextlib.contextmanager
def writing(store: Path, *, on_wait: Callable[[], None] | None = None) -> Iterator[bool]:
    """Hold ``store``'s write lock for the block; yield whether another holder had to be waited for.

    Parameters
    ----------
    store : pathlib.Path
        The store (its lock file lies beside it).
    on_wait : callable, keyword-only, optional
        Called once if the lock is held elsewhere, before waiting for it (no timeout).
    """
    key = lock_path(store).as_posix()
    if _held().get(key) == "write":
        yield False
        return
    key, lock = _lock(store)
    waited = _acquire(lock.acquire_write, on_wait)
    with _holding(key, lock, "write"):
        yield waited


@contextlib.contextmanager
def try_writing(store: Path) -> Iterator[bool]:
    """Hold ``store``'s write lock if it is free (or this thread holds it); yield whether it is held."""
    key = lock_path(store).as_posix()
    if _held().get(key) == "write":
        yield True
        return
    key, lock = _lock(store)
    try:
        lock.acquire_write(blocking=False)
    except Timeout:
        lock.close()
        yield False
        return
    with _holding(key, lock, "write"):
        yield True


@contextlib.contextmanager
def reading(stores: Iterable[Path], *, on_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """Hold read locks on ``stores`` (sorted, each once) for the block; waits for their writers.

    ``on_wait`` is called before waiting for a writer (once per store held elsewhere).
    """
    with contextlib.ExitStack() as stack:
        for store in sorted({Path(s) for s in stores}):
            stack.enter_context(_reading(store, on_wait))
        yield


@contextlib.contextmanager
def _reading(store: Path, on_wait: Callable[[], None] | None) -> Iterator[None]:
    key = lock_path(store).as_posix()
    if key in _held():  # this thread writes or reads it already
        yield
        return
    key, lock = _lock(store)
    _acquire(lock.acquire_read, on_wait)
    with _holding(key, lock, "read"):
        yield
