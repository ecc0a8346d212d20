"""Run a serial compiled kernel over bands of rows on a thread pool, reporting each finished band.

The synthetic camera's kernels are serial ``nogil`` numba functions of a row range; this module
splits the rows into bands, hands them to ``threads`` worker threads from a shared queue (a
thread slowed by another process simply takes fewer bands) and calls ``progress(done, total)``
in the calling thread as bands finish — the stage's progress callback, so the run's progress bar
moves during a render. Each band writes disjoint rows of the output, so the result does not
depend on the band size, the thread count or the order the bands finish in.
"""

from __future__ import annotations

from collections.abc import Callable

#: Progress callback: ``(bands done, bands in all)``.
ProgressFn = Callable[[int, int], None]


def kernel_threads(requested: int) -> int:
    """Threads for the camera's kernels: ``requested``, at most numba's ``NUMBA_NUM_THREADS``."""
    from lfgraph_plugins import threads

    return max(1, min(int(requested), threads.kernel_threads()))


def band_ranges(n: int, band: int) -> list[tuple[int, int]]:
    """Half-open ``[start, stop)`` ranges of ``band`` rows covering ``range(n)``."""
    if band < 1:
        raise ValueError(f"band must be ≥ 1, got {band}")
    return [(b, min(n, b + band)) for b in range(0, n, band)]


def run_bands(kernel: Callable[[int, int], object], n: int, *, band: int, threads: int,
              progress: ProgressFn | None = None, done: int = 0, total: int | None = None) -> int:
    """Call ``kernel(start, stop)`` for every band of :func:`band_ranges`; return bands done.

    Parameters
    ----------
    kernel : callable
        ``kernel(start, stop)``, thread-safe for disjoint bands (a ``nogil`` kernel).
    n : int
        Rows in all.
    band : int, keyword-only
        Rows per band.
    threads : int, keyword-only
        Worker threads (1: the bands run in the calling thread).
    progress : callable, keyword-only, optional
        ``progress(done, total)`` after each band, in the calling thread.
    done, total : int, keyword-only
        Bands already done before this call and the grand total (several calls can share one
        progress count); ``total`` defaults to ``done`` + this call's bands.
    """
    ranges = band_ranges(n, band)
    total = done + len(ranges) if total is None else total
    if threads <= 1 or len(ranges) <= 1:
        for start, stop in ranges:
            kernel(start, stop)
            done += 1
            if progress is not None:
                progress(done, total)
        return done
    from concurrent.futures import ThreadPoolExecutor, as_completed

    with ThreadPoolExecutor(max_workers=min(threads, len(ranges)), thread_name_prefix="synthetic-camera") as pool:
        futures = [pool.submit(kernel, start, stop) for start, stop in ranges]
        try:
            for fut in as_completed(futures):
                fut.result()
                done += 1
                if progress is not None:
                    progress(done, total)
        except BaseException:  # a failed band (or Ctrl-C): drop the bands not started yet
            for fut in futures:
                fut.cancel()
            raise
    return done
