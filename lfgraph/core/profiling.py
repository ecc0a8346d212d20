"""Where one node's time goes: its stage's compute (``kernel``), reading its input stores
(``read``), writing its store (``write``) and the rest (``other``), measured in the run itself.

The engine gives every attempt at a node a :class:`NodeClock` (:func:`clocking`) and wraps the
real work in :func:`timed`: the stage's ``run`` in ``kernel``, opening an input store and every
chunk read from it (:mod:`lfgraph.store.chunkread`, also when a lazily read input is only read
while the output is written) in ``read``, ``write_store`` in ``write``. Each part's time is
*exclusive*: a chunk read inside the stage's ``run`` counts as ``read``, not ``kernel``, so the
parts never overlap and ``other`` — the node's wall time less the three — is what is left
(locks, the reuse decision, provenance, side files). Only the thread running the node is timed:
the work of threads a stage starts itself counts where that thread waits for it.
"""

from __future__ import annotations

import contextlib
import contextvars
import threading
import time
from typing import Iterator

#: The parts, in the order reports show them; ``other`` is the node's wall time less the rest.
PARTS = ("kernel", "read", "write", "other")
MEASURED = PARTS[:-1]

_clock: contextvars.ContextVar[NodeClock | None] = contextvars.ContextVar("lfgraph_node_clock", default=None)


class NodeClock:
    """Exclusive time per part of one attempt at a node, on the thread that runs it."""

    __slots__ = ("parts", "thread", "_nested")

    def __init__(self) -> None:
        self.parts = dict.fromkeys(MEASURED, 0.0)
        self.thread = threading.get_ident()
        self._nested: list[float] = []  # per open part: time spent in parts opened inside it

    @contextlib.contextmanager
    def part(self, name: str) -> Iterator[None]:
        """Count the time inside, less that of parts nested in it, as ``name``."""
        start = time.perf_counter()
        self._nested.append(0.0)
        try:
            yield
        finally:
            elapsed = time.perf_counter() - start
            inner = self._nested.pop()
            self.parts[name] += elapsed - inner
            if self._nested:
                self._nested[-1] += elapsed

    def split(self, wall: float) -> dict[str, float]:
        """``{kernel, read, write, other}`` seconds of an attempt that took ``wall`` seconds."""
        out = dict(self.parts)
        out["other"] = wall - sum(out.values())
        return out


@contextlib.contextmanager
def clocking(clock: NodeClock) -> Iterator[NodeClock]:
    """Make ``clock`` the one :func:`timed` adds to, in this context."""
    token = _clock.set(clock)
    try:
        yield clock
    finally:
        _clock.reset(token)


@contextlib.contextmanager
def timed(name: str) -> Iterator[None]:
    """Time the block as part ``name`` of the node running here (nothing outside a node, or on
    another thread than the node's)."""
    clock = _clock.get()
    if clock is None or clock.thread != threading.get_ident():
        yield
        return
    with clock.part(name):
        yield
