"""Per-node leases on object storage: concurrent runs on one prefix wait for or reuse each other.

A node's store ``{capture}/{node}.zarr`` has a lease object beside it,
``{capture}/.{node}.zarr.lease`` (JSON: ``owner``, ``nonce``, ``ttl``, ``expires``, ``state``).
All writes of it are conditional (:mod:`lfgraph.store.conditional`: ``If-None-Match: *`` to
create, ``If-Match: <ETag>`` to change), so of two runs racing for it exactly one wins:

* **take**: create the object (``If-None-Match: *``). If it exists it is taken over —
  ``If-Match`` on the version just read — only when it is *released* or *stale*:
  its ``expires`` is more than :data:`CLOCK_SKEW` seconds in the past by this machine's
  clock, or this waiter has seen the same version for longer than its ``ttl`` (a live holder
  renews every ``ttl / 3``; this second rule needs no clocks to agree). Else the waiter says
  once that it waits and polls.
* **renew**: while the node runs, a thread rewrites it every ``ttl / 3`` with a later
  ``expires`` (``If-Match`` on its own last version). A renewal that finds another version has
  lost the lease: :attr:`Lease.lost` is set, and the store write checks it before every chunk and
  before its marker (:func:`lfgraph.store.remote.write_remote_store`), so a writer that lost its
  lease never marks a store complete.
* **release**: rewritten with ``state: released`` (``If-Match`` on its last version; the object
  stays, a few hundred bytes, and the next taker replaces it).

The ``ttl`` is :data:`DEFAULT_TTL` seconds (environment ``LFGRAPH_LEASE_SECONDS``).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Callable, Iterator

from lfgraph.store.conditional import current_token, put_if_absent, put_if_match
from lfgraph.store.integrity import StoreError
from lfgraph.store.objectfs import RemoteLocation

#: Seconds a lease lives without renewal (environment ``LFGRAPH_LEASE_SECONDS`` overrides).
DEFAULT_TTL = 60.0
#: Seconds machines' clocks may disagree (an ``expires`` this far past is stale for everyone).
CLOCK_SKEW = 60.0
#: Seconds between two looks at a lease held by someone else.
POLL = 0.25


class LeaseLost(StoreError):
    """This run's lease on a node was taken over by another run: its store is not committed."""


def lease_location(store: RemoteLocation) -> RemoteLocation:
    """The lease object of a store: ``.{name}.lease`` beside it."""
    parent = store.url.rsplit("/", 1)[0]
    return RemoteLocation(f"{parent}/.{store.name}.lease", store.storage_options)


def lease_ttl() -> float:
    """The lease lifetime in seconds: ``LFGRAPH_LEASE_SECONDS`` or :data:`DEFAULT_TTL`."""
    try:
        return max(float(os.environ.get("LFGRAPH_LEASE_SECONDS", DEFAULT_TTL)), 0.5)
    except ValueError:
        return DEFAULT_TTL


def _owner() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


@dataclass
class Lease:
    """One node's lease held by this process (see the module's docstring)."""

    fs: object
    location: RemoteLocation
    ttl: float
    owner: str = field(default_factory=_owner)
    token: str | None = None
    nonce: str = ""
    lost: threading.Event = field(default_factory=threading.Event)
    took_over: str | None = None

    @property
    def key(self) -> str:
        return self.location.path

    def _body(self, state: str = "held") -> bytes:
        self.nonce = uuid.uuid4().hex
        return json.dumps({"written_by": "lfgraph", "kind": "lease", "owner": self.owner, "nonce": self.nonce,
                           "ttl": self.ttl, "expires": time.time() + self.ttl, "state": state}).encode()

    def check(self) -> None:
        """Raise :class:`LeaseLost` when the lease was taken over (called before every write)."""
        if self.lost.is_set():
            raise LeaseLost(self.location.url, "another lfgraph run took this node's lease over while this "
                                               "run wrote it; nothing here was marked complete by this run")

    def renew(self) -> bool:
        """Rewrite the lease with a later expiry if it is still this run's; False (and
        :attr:`lost` set) when another version replaced it."""
        if self.lost.is_set():
            return False
        body = self._body()
        token = put_if_match(self.fs, self.key, body, self.token)
        if token is None and not self._is_mine(body):
            self.lost.set()
            return False
        self.token = token or current_token(self.fs, self.key)
        return True

    def _is_mine(self, body: bytes) -> bool:
        """True when the object holds exactly ``body`` (a retried write that was applied)."""
        try:
            return self.fs.cat_file(self.key) == body
        except OSError:
            return False

    def release(self) -> None:
        """Mark the lease released (only if it is still this run's version)."""
        if not self.lost.is_set() and self.token is not None:
            put_if_match(self.fs, self.key, self._body("released"), self.token)


def _read(fs, key: str) -> tuple[str | None, dict]:
    """The lease's token then its body (read in this order: the body is never older than the token)."""
    token = current_token(fs, key)
    if token is None:
        return None, {}
    try:
        doc = json.loads(fs.cat_file(key))
    except (OSError, ValueError):
        doc = {}
    return token, doc if isinstance(doc, dict) else {}


@dataclass
class _Watch:
    """What a waiter has seen of someone else's lease: the version and since when (monotonic)."""

    token: str | None = None
    since: float = 0.0

    def stale(self, token: str, doc: dict) -> str | None:
        """Why the lease (``token``, ``doc``) may be taken over, or ``None`` while it is live."""
        now = time.monotonic()
        if token != self.token:
            self.token, self.since = token, now
        if doc.get("state") == "released":
            return "released"
        expires, ttl = doc.get("expires"), doc.get("ttl")
        if isinstance(expires, (int, float)) and expires + CLOCK_SKEW < time.time():
            return f"expired {time.time() - expires:.0f} s ago"
        if not isinstance(ttl, (int, float)) or doc.get("kind") != "lease":
            ttl = DEFAULT_TTL  # not a lease body lfgraph wrote: wait a default lifetime unchanged
        if now - self.since > ttl:
            return f"not renewed for {now - self.since:.1f} s (ttl {ttl:g} s)"
        return None


def acquire(fs, store: RemoteLocation, *, on_wait: Callable[[], None] | None = None,
            ttl: float | None = None) -> Lease:
    """Take the lease of ``store`` (waiting while another run holds it); see the module docstring."""
    lease = Lease(fs, lease_location(store), ttl or lease_ttl())
    watch, said = _Watch(), False
    while True:
        body = lease._body()
        token = put_if_absent(fs, lease.key, body)
        if token is not None or lease._is_mine(body):
            lease.token = token or current_token(fs, lease.key)
            return lease
        seen, doc = _read(fs, lease.key)
        if seen is None:
            continue  # released and removed meanwhile: create it again
        why = watch.stale(seen, doc)
        if why is not None:
            body = lease._body()
            token = put_if_match(fs, lease.key, body, seen)
            if token is not None or lease._is_mine(body):
                lease.token = token or current_token(fs, lease.key)
                lease.took_over = None if why == "released" else f"{doc.get('owner', '?')}, {why}"
                return lease
            continue
        if not said and on_wait is not None:
            on_wait()
            said = True
        time.sleep(POLL)


def _renewing(lease: Lease, stop: threading.Event) -> None:
    """Renew every ``ttl / 3``; unreachable storage for a whole ``ttl`` counts as the lease lost
    (another run may take it over from then on)."""
    renewed = time.monotonic()
    while not stop.wait(lease.ttl / 3):
        try:
            if not lease.renew():
                return
            renewed = time.monotonic()
        except Exception:  # noqa: BLE001 - a network error: try again next tick
            if time.monotonic() - renewed > lease.ttl:
                lease.lost.set()
                return


@contextlib.contextmanager
def holding(fs, store: RemoteLocation, *, on_wait: Callable[[], None] | None = None,
            on_takeover: Callable[[str], None] | None = None) -> Iterator[Lease]:
    """Hold the lease of ``store`` for the block (renewed meanwhile, released at the end)."""
    lease = acquire(fs, store, on_wait=on_wait)
    if lease.took_over and on_takeover is not None:
        on_takeover(lease.took_over)
    stop = threading.Event()
    renewer = threading.Thread(target=_renewing, args=(lease, stop), daemon=True, name="lfgraph-lease")
    renewer.start()
    try:
        yield lease
    finally:
        stop.set()
        renewer.join()
        with contextlib.suppress(Exception):  # an unreachable server: the lease expires by itself
            lease.release()
