"""Run a GIL-releasing kernel over independent pieces of work on threads.

The built-in stages' compiled kernels are serial ``nogil`` functions; they use both cores by
taking pieces (views, tiles, rows) from one shared queue, so a thread slowed by another
process's load simply takes fewer pieces (no static split as with ``prange``).
"""

from __future__ import annotations


def kernel_threads() -> int:
    """Return the worker threads for kernels: numba's thread count (``NUMBA_NUM_THREADS``,
    default the cores)."""
    import numba

    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def map_threaded(fn, items, *, name: str) -> list:
    """Return ``[fn(item) for item in items]``, computed on a thread pool when there are
    several items and several threads (``fn`` must release the GIL to gain).

    Parameters
    ----------
    fn : callable
        Called once per item; calls must be safe side by side.
    items : iterable
        The pieces of work.
    name : str, keyword-only
        Prefix of the worker threads' names.

    Examples
    --------
    >>> map_threaded(lambda x: x * x, range(4), name="square")
    [0, 1, 4, 9]
    """
    items = list(items)
    workers = min(len(items), kernel_threads())
    if workers <= 1:
        return [fn(item) for item in items]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix=name) as pool:
        return list(pool.map(fn, items))
