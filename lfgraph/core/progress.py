"""Progress of a run: which stage of which capture is running, and how far it is.

The engine feeds a :class:`Progress` from the scheduler (a task started / finished) and a stage
may report its own steps with :func:`report` (``report(done, total)``: per chunk, per ROI, per
view row …) so the display moves during a long stage. Stages call it unconditionally: outside a
run, or in a worker process that draws nothing, it does nothing.

On a terminal one status line is redrawn in place (``\\r`` + erase-to-end-of-line, cut to the
terminal's width) and erased when the run ends, so nothing is left behind for the summary to
follow. Elsewhere (a pipe, a log file) plain lines are printed, no control characters: one per
finished task and, for a long task, at most one every ``interval`` seconds.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from contextlib import contextmanager
from typing import Iterator, TextIO

_local = threading.local()  # the (capture, node) a worker thread is running
_active: "Progress | None" = None  # the display of the run in this process, if any
_lock = threading.RLock()  # one writer at a time on the output


def report(done: float, total: float, *, what: str = "") -> None:
    """Tell the run's display that the calling stage has done ``done`` of ``total`` steps.

    Parameters
    ----------
    done, total : float
        Steps completed and expected (``total`` > 0).
    what : str, keyword-only
        What a step is (``"ROI"``, ``"view row"``), shown beside the fraction.
    """
    board = _active
    if board is None or total <= 0:
        return
    key = getattr(_local, "task", None) or board.only_task()  # a stage's own thread pool
    if key is not None:
        board.advance(key, min(max(done / total, 0.0), 1.0), f"{what} {int(done)}/{int(total)}".strip())


@contextmanager
def task(capture: str, node: str) -> Iterator[None]:
    """Mark the calling thread as running ``node`` of ``capture`` (the engine wraps ``Stage.run``)."""
    previous = getattr(_local, "task", None)
    _local.task = (capture, node)
    board = _active
    if board is not None:
        board.begin((capture, node))
    try:
        yield
    finally:
        _local.task = previous


class Progress:
    """The display of one run: tasks done of total, the running tasks and their fractions.

    Parameters
    ----------
    total : int
        Number of tasks (capture × node) in the run.
    out : file, optional
        Where to draw (default ``sys.stderr``).
    terminal : bool, optional
        Redraw one line in place; default ``out.isatty()``.
    interval : float, optional
        Seconds between redraws (terminal, default 0.2) or between plain lines of a running task
        (default 10).
    """

    def __init__(self, total: int, *, out: TextIO | None = None, terminal: bool | None = None,
                 interval: float | None = None):
        self.total = total
        self.out = out if out is not None else sys.stderr
        self.terminal = bool(self.out.isatty()) if terminal is None else terminal
        self.interval = interval if interval is not None else (0.2 if self.terminal else 10.0)
        self.done = 0
        self.start = time.perf_counter()
        self.running: dict[tuple[str, str], tuple[float, str, float]] = {}  # key → (fraction, step, since)
        self._printed: dict[tuple[str, str], float] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._drawn = False
        self._closed = False

    # -- events -------------------------------------------------------------------------------
    def begin(self, key: tuple[str, str]) -> None:
        """Task ``(capture, node)`` started."""
        with self._lock:
            if key not in self.running:
                self.running[key] = (0.0, "", time.perf_counter())

    def only_task(self) -> tuple[str, str] | None:
        """The running task when exactly one runs (whom a report from a helper thread is for)."""
        with self._lock:
            return next(iter(self.running)) if len(self.running) == 1 else None

    def advance(self, key: tuple[str, str], fraction: float, step: str = "") -> None:
        """Task ``key`` is ``fraction`` done (its own steps); plain mode prints now and then."""
        now = time.perf_counter()
        with self._lock:
            since = self.running.get(key, (0.0, "", now))[2]
            self.running[key] = (fraction, step, since)
            due = now - self._printed.get(key, since) >= self.interval
            if due:
                self._printed[key] = now
        if due and self.terminal:
            self._draw()  # a task's step shows at once (each task at most once per interval)
        elif due:
            self._line(f"{key[1]} {key[0]}: {100 * fraction:.0f}% {step}".rstrip())

    def finish(self, key: tuple[str, str], status: str = "done", seconds: float | None = None) -> None:
        """Task ``key`` ended with ``status`` (computed / reused / failed / skipped)."""
        with self._lock:
            self.done += 1
            self.running.pop(key, None)
            self._printed.pop(key, None)
            done = self.done
        if not self.terminal:
            took = f" {seconds:.2f}s" if seconds is not None else ""
            self._line(f"[{done}/{self.total}] {key[1]} {key[0]}: {status}{took}")

    # -- drawing ------------------------------------------------------------------------------
    def status_line(self, width: int) -> str:
        """The one-line status: bar, tasks done, each running task with its fraction, elapsed."""
        with self._lock:
            done, running = self.done, dict(self.running)
        partial = sum(f for f, _, _ in running.values())
        frac = (done + partial) / self.total if self.total else 1.0
        bar = "#" * int(20 * frac)
        parts = [f"[{bar:<20}] {done}/{self.total} {100 * frac:3.0f}%"]
        for (capture, node), (f, step, _) in sorted(running.items(), key=lambda kv: kv[1][2]):
            parts.append(f"{node} {capture} {100 * f:.0f}%" + (f" ({step})" if step else ""))
        parts.append(f"{time.perf_counter() - self.start:.0f}s")
        line = " | ".join(parts)
        return line if len(line) < width else line[: max(width - 2, 1)] + "…"

    def _draw(self) -> None:
        with _lock:
            if self._closed:
                return
            width = shutil.get_terminal_size((100, 24)).columns
            self.out.write("\r" + self.status_line(width) + "\x1b[K")
            self.out.flush()
            self._drawn = True

    def _line(self, text: str) -> None:
        with _lock:
            self.out.write(f"lfgraph: {text}\n")
            self.out.flush()

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self._draw()

    def __enter__(self) -> "Progress":
        global _active
        _active = self
        if self.terminal:
            self._draw()
            self._thread = threading.Thread(target=self._loop, name="lfgraph-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        global _active
        _active = None
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        with _lock:
            self._closed = True
            if self.terminal and self._drawn:
                self.out.write("\r\x1b[K")  # erase the status line: the summary starts on a clean line
                self.out.flush()
