"""A workdir at a glance (``lfgraph inspect WORKDIR``): every capture × node with its state, size and age.

Without a pipeline only the workdir itself speaks: each ``{capture}/{node}.zarr`` (and
``_groups/{group}/{node}.zarr``) is *complete* or *incomplete*. With a compiled pipeline
(:class:`lfgraph.plan.compile.Plan`) every node the pipeline plans is listed, and a stored
node's state is the reuse decision a run would take (:func:`lfgraph.run.reuse.up_to_date`):

========================  =====================================================================
state                     meaning
========================  =====================================================================
``complete``              a run would reuse the store
``stale``                 complete, but written with another fingerprint (params, inputs or code changed)
``missing``               no store
``failed``                the last run's ``results.csv`` names the node failed or skipped
``incomplete``            a store without its complete marker (interrupted, damaged, side files pending)
``corrupt``               complete marker, but a chunk fails its checksum
``not persisted``         ``persist: false``: never stored
========================  =====================================================================

A folder without lfgraph's workdir marker (:data:`lfgraph.store.integrity.MARKER`) is refused.
"""

from __future__ import annotations

import csv
import re
import time
from dataclasses import dataclass
from pathlib import Path

from lfgraph.model import ATTR_FINGERPRINT
from lfgraph.run.outcomes import FAILED, SKIPPED
from lfgraph.run.results import RESULTS_CSV
from lfgraph.run.reuse import CORRUPT_NOTE, SIDE_FILES_NOTE, up_to_date
from lfgraph.store.integrity import MARKER, StoreError, read_marker
from lfgraph.store.ownership import WorkdirRefused
from lfgraph.store.stores import is_complete, read_attrs, store_bytes, written_at

COMPLETE, STALE, MISSING, FAILED_LAST, INCOMPLETE, CORRUPT, NOT_PERSISTED = (
    "complete", "stale", "missing", "failed", "incomplete", "corrupt", "not persisted")
#: Every state, in the order a summary counts them.
STATES = (COMPLETE, STALE, MISSING, FAILED_LAST, INCOMPLETE, CORRUPT, NOT_PERSISTED)
#: The folder of group nodes' stores (:mod:`lfgraph.plan.groups`).
GROUPS_DIR = "_groups"
#: Told when the state of the stores is read without a pipeline.
NEEDS_PIPELINE = "staleness (inputs, params or code changed) is known only against a pipeline: pass --pipeline P.yaml"


@dataclass(frozen=True)
class NodeState:
    """One capture × node of a workdir.

    Attributes
    ----------
    capture, node : str
        The capture (``_groups/{group}`` for a group node) and the pipeline node.
    state : str
        One of :data:`STATES`.
    store : pathlib.Path or None
        The store folder (``None`` for a node not persisted).
    size : int or None
        Bytes on disk of the store (``None`` when there is none).
    age : float or None
        Seconds since the store was completed (``None`` when unknown).
    detail : str
        Why, for a state other than ``complete`` (the error of a failed node, the reuse decision).
    """

    capture: str
    node: str
    state: str
    store: Path | None
    size: int | None = None
    age: float | None = None
    detail: str = ""


def check_workdir(workdir: Path) -> None:
    """Raise :class:`~lfgraph.store.ownership.WorkdirRefused` unless lfgraph wrote ``workdir``.

    Raises
    ------
    WorkdirRefused
        Not a folder, or a folder without a workdir marker (``kind: workdir``).
    """
    workdir = Path(workdir)
    if not workdir.is_dir():
        raise WorkdirRefused(workdir, "no such folder")
    marker = read_marker(workdir)
    if marker is None or marker.get("kind") != "workdir":
        raise WorkdirRefused(workdir, f"not a workdir lfgraph wrote (no workdir marker {MARKER}); "
                                      "lfgraph inspect reads only workdirs written by lfgraph run")


def _size_age(store: Path, now: float) -> tuple[int | None, float | None]:
    """Bytes on disk and seconds since completion (the marker's time, else the folder's mtime)."""
    if not store.is_dir():
        return None, None
    stamp = written_at(store) or store.stat().st_mtime
    return store_bytes(store), max(now - stamp, 0.0)


def found_stores(workdir: Path) -> list[tuple[str, str, Path]]:
    """``(capture, node, store)`` of every ``*.zarr`` folder in the workdir, sorted.

    Hidden names (caches, temporaries of an interrupted write) are skipped.
    """
    workdir = Path(workdir)
    out = []
    for folder in sorted(p for p in workdir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        parents = sorted(folder.iterdir()) if folder.name == GROUPS_DIR else [folder]
        for parent in (p for p in parents if p.is_dir() and not p.name.startswith(".")):
            capture = parent.relative_to(workdir).as_posix()
            for store in sorted(parent.glob("*.zarr")):
                if store.is_dir() and not store.name.startswith("."):
                    out.append((capture, store.name[: -len(".zarr")], store))
    return out


def scan_stores(workdir: Path, *, now: float | None = None) -> list[NodeState]:
    """What the workdir itself says: each store complete or incomplete, its size and age.

    Parameters
    ----------
    workdir : pathlib.Path
        A workdir lfgraph wrote (checked with :func:`check_workdir`).
    now : float, keyword-only, optional
        The time ages are counted from (default: now).

    Returns
    -------
    list of NodeState
    """
    check_workdir(workdir)
    now = time.time() if now is None else now
    states = []
    for capture, node, store in found_stores(workdir):
        size, age = _size_age(store, now)
        state, detail = (COMPLETE, "") if is_complete(store) else (INCOMPLETE, _why_incomplete(store))
        states.append(NodeState(capture, node, state, store, size, age, detail))
    return states


def _why_incomplete(store: Path) -> str:
    from lfgraph.store.integrity import check_store

    try:
        check_store(store)
    except StoreError as exc:
        return exc.reason
    return "not marked complete"


def last_failures(workdir: Path) -> dict[tuple[str, str], str]:
    """``(capture, node) → error`` of the nodes the last run's ``results.csv`` names failed or skipped.

    The ``status`` column is ``ok`` or ``NODE STATUS: ERROR`` joined by ``; ``
    (:func:`lfgraph.run.results.gather_rows`); an absent or unreadable file names none.
    """
    path = Path(workdir) / RESULTS_CSV
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}
    pattern = re.compile(rf"(?:^|; )([^\s;]+) ({FAILED}|{SKIPPED}): (.*?)(?=; [^\s;]+ (?:{FAILED}|{SKIPPED}): |$)")
    out: dict[tuple[str, str], str] = {}
    for row in rows:
        status = row.get("status") or ""
        for node, what, error in pattern.findall(status if status != "ok" else ""):
            out[(row.get("capture") or "", node)] = f"{what} in the last run: {error}"
    return out


def scan_plan(plan, *, now: float | None = None) -> list[NodeState]:
    """Every node a compiled pipeline plans in ``plan.workdir``, with the state a run would find.

    The decision is the engine's reuse decision (:func:`lfgraph.run.reuse.up_to_date`, every
    chunk's checksum re-read): ``complete`` is exactly what a run would reuse.

    Parameters
    ----------
    plan : lfgraph.plan.compile.Plan
        The pipeline compiled for this workdir.
    now : float, keyword-only, optional
        The time ages are counted from (default: now).

    Returns
    -------
    list of NodeState
        In the plan's order (captures, then nodes in dependency order).
    """
    check_workdir(plan.workdir)
    now = time.time() if now is None else now
    failures = last_failures(plan.workdir)
    states = []
    for (capture, node), task in plan.tasks.items():
        if not task.persist:
            states.append(NodeState(capture, node, NOT_PERSISTED, None, detail="persist: false"))
            continue
        store = Path(task.store)
        size, age = _size_age(store, now)
        state, detail = _stored_state(task, store)
        if (capture, node) in failures and state != COMPLETE:
            state, detail = FAILED_LAST, failures[(capture, node)]
        states.append(NodeState(capture, node, state, store, size, age, detail))
    return states


def _stored_state(task, store: Path) -> tuple[str, str]:
    """The state of one planned, persisted node's store and why."""
    if not store.exists():
        return MISSING, "no store"
    if not is_complete(store):
        return INCOMPLETE, _why_incomplete(store)
    reason = up_to_date(store, task.fingerprint, task.context.artifact_dir)
    if reason is None:
        return COMPLETE, ""
    if reason.startswith(CORRUPT_NOTE):
        return CORRUPT, reason[len(CORRUPT_NOTE):]
    if reason.startswith(SIDE_FILES_NOTE):  # a side file missing or changed
        return CORRUPT, reason[len(SIDE_FILES_NOTE):]
    stored = (read_attrs(store) or {}).get(ATTR_FINGERPRINT)
    if stored != task.fingerprint:
        return STALE, "its params, inputs or code changed since it was written (fingerprint differs)"
    return INCOMPLETE, "its side files were not completely written"


def format_size(size: int | None) -> str:
    """Bytes as ``12.3 MB`` (decimal units); ``-`` for none."""
    if size is None:
        return "-"
    value = float(size)
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if value < 1000 or unit == "TB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{size} B"


def format_age(age: float | None) -> str:
    """Seconds as ``45 s``, ``12 min``, ``3.5 h`` or ``2.0 d``; ``-`` for none."""
    if age is None:
        return "-"
    if age < 90:
        return f"{age:.0f} s"
    if age < 5400:
        return f"{age / 60:.0f} min"
    if age < 2 * 86400:
        return f"{age / 3600:.1f} h"
    return f"{age / 86400:.1f} d"


def format_table(states: list[NodeState]) -> list[str]:
    """Lines of a table: capture, node, state, size, age, detail; then the count per state."""
    header = ("capture", "node", "state", "size", "age")
    rows = [(s.capture, s.node, s.state, format_size(s.size), format_age(s.age), s.detail) for s in states]
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    for row in rows:
        cells = [c.ljust(w) for c, w in zip(row, widths)]
        lines.append("  ".join(cells + ([row[-1]] if row[-1] else [])).rstrip())
    counts = {state: sum(s.state == state for s in states) for state in STATES}
    lines.append(", ".join(f"{n} {state}" for state, n in counts.items() if n) or "no stores")
    return lines
