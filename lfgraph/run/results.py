"""Per-capture × ROI results gathered from every node of a run: ``results.csv`` and the JSON summary.

The engine knows no stage: it asks each node's stage for its table (:meth:`lfgraph.Stage.table`,
by default the convention of :func:`lfgraph.plugins.stage.roi_table`) and joins the tables on (capture,
ROI). ``results.csv`` has one row per capture and ROI — a capture without any ROI figure gets
one row with an empty ``roi`` — with the columns ``capture, roi, status`` first; ``status`` is
``ok`` or names the failed / skipped nodes. The group nodes' rows follow, ``_groups/{group}`` in
the ``capture`` column. NaN is written as an empty cell.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from lfgraph.run.outcomes import FAILED, SKIPPED, STATUSES, SUCCEEDED

RESULTS_CSV = "results.csv"
FIXED_COLUMNS = ("capture", "roi", "status")


def gather_rows(plan, results) -> list[dict[str, Any]]:
    """Rows of ``results.csv``: one per capture × ROI, joined over the plan's nodes, then one per
    group × ROI of the group nodes.

    A group's rows carry ``_groups/{group}`` in the ``capture`` column — the folder of its stores
    (``{workdir}/{capture}/{node}.zarr`` holds for both kinds of row) — and come after every
    capture's, so a reader of the capture rows sees them as before. Their ``roi`` is whatever the
    group stage's table names (a pose, a member capture …); their ``status`` names the failed or
    skipped group nodes.

    Parameters
    ----------
    plan : lfgraph.plan.compile.Plan
        The compiled pipeline.
    results : list of lfgraph.run.execute.NodeResult
        What :func:`lfgraph.run.execute.run_plan` returned.

    Returns
    -------
    list of dict
        ``capture``, ``roi``, ``status`` then ``NODE.VAR[.LABEL]`` columns.
    """
    by_key = {(r.capture, r.node): r for r in results}
    rows: list[dict[str, Any]] = []
    # the captures (in the plan's order), then the groups' keys (``_groups/NAME``) of the group nodes
    for capture in dict.fromkeys([*plan.captures, *(c for c, _ in plan.tasks)]):
        rows += _rows_of(plan, by_key, capture)
    return rows


def _rows_of(plan, by_key: dict, capture: str) -> list[dict[str, Any]]:
    """The rows of one capture (or group key ``_groups/NAME``): one per ROI of its nodes' tables."""
    nodes = [n for n in plan.node_order if (capture, n) in by_key]
    bad = [by_key[(capture, n)] for n in nodes if by_key[(capture, n)].status not in SUCCEEDED]
    status = "ok" if not bad else "; ".join(f"{r.node} {r.status}: {r.error}" for r in bad)
    per_roi: dict[str, dict[str, Any]] = {}
    problems: list[str] = []
    for node in nodes:
        result = by_key[(capture, node)]
        if result.status not in SUCCEEDED:
            continue
        task = plan.tasks[(capture, node)]
        if not task.persist:  # no store: the figures came with the result (none if not computed)
            if isinstance(result.table, str):
                problems.append(result.table)
            table = result.table if isinstance(result.table, dict) else {}
        else:
            try:
                table = task.stage.table(open_unchunked(task.store), task.context)
            except Exception as exc:  # noqa: BLE001 - a table must never break the run's exit
                problems.append(f"{node} table failed: {type(exc).__name__}: {exc}")
                continue
        for roi, cols in (table or {}).items():
            per_roi.setdefault(str(roi), {}).update({f"{node}.{k}": v for k, v in cols.items()})
    if problems:
        status = "; ".join(([] if status == "ok" else [status]) + problems)
    if not per_roi:
        return [{"capture": capture, "roi": "", "status": status}]
    return [{"capture": capture, "roi": roi, "status": status, **cols} for roi, cols in per_roi.items()]


class ResultsStream:
    """``results.csv`` as a batch runs in waves: each finished capture's rows (:meth:`add`), the
    file rewritten atomically with every capture finished so far, in the order of the final
    file — so an interrupted batch leaves a valid ``results.csv`` of what it completed.

    Rewrites are spaced so that they cost at most about 1/:attr:`SPACING` of the run's time (a
    rewrite of ``n`` rows takes ``O(n)``); the first finished capture is written at once. A file
    that cannot be written stops the stream (the final write after the run reports why).
    """

    SPACING = 20.0

    def __init__(self, plan):
        self.plan = plan
        self.by_capture: dict[str, list[dict[str, Any]]] = {}
        self.order = list(dict.fromkeys([*plan.captures, *(c for c, _ in plan.tasks)]))
        self._next = 0.0
        self._broken = False

    def add(self, capture: str, results: list) -> None:
        """A capture (or group) finished with these node results: take its rows, maybe rewrite."""
        import time

        self.by_capture[capture] = _rows_of(self.plan, {(r.capture, r.node): r for r in results}, capture)
        now = time.perf_counter()
        if self._broken or now < self._next:
            return
        try:
            write_results_csv(self.plan.workdir, self.rows())
        except Exception:  # noqa: BLE001 - reported by the final write, never a failure mid-run
            self._broken = True
        self._next = time.perf_counter() + self.SPACING * (time.perf_counter() - now)

    def rows(self, *, complete: bool = False) -> list[dict[str, Any]] | None:
        """The rows so far in the final order; with ``complete``, ``None`` unless every capture
        and group has finished."""
        if complete and len(self.by_capture) < len(self.order):
            return None
        return [row for c in self.order if c in self.by_capture for row in self.by_capture[c]]


def open_unchunked(path: Path):
    """A complete store opened lazily without dask (reading a few ``(roi,)`` values needs none)."""
    import xarray as xr

    from lfgraph.store.stores import is_complete

    if not isinstance(path, (str, os.PathLike)):  # a store on object storage
        from lfgraph.store.remote import open_remote_store

        return open_remote_store(path)
    if not is_complete(Path(path)):
        raise FileNotFoundError(f"{path}: no complete lfgraph store here")
    return xr.open_zarr(str(path), chunks=None)


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The CSV header: the fixed columns, then every other column in order of first appearance."""
    out = list(FIXED_COLUMNS)
    for row in rows:
        out += [k for k in row if k not in out]
    return out


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return value


def format_csv(rows: list[Mapping[str, Any]]) -> str:
    """``rows`` as CSV text (header first; NaN as an empty cell; floats in full precision)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns(rows), lineterminator="\n", restval="")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(v) for k, v in row.items()})
    return buf.getvalue()


def write_results_csv(workdir: Path, rows: list[Mapping[str, Any]]) -> Path:
    """Write ``{workdir}/results.csv`` (:func:`write_workdir_file`)."""
    return write_workdir_file(workdir, RESULTS_CSV, format_csv(rows))


def write_workdir_file(workdir: Path, name: str, text: str) -> Path:
    """Write the workdir's file ``name`` (``results.csv``, ``profile.csv``) atomically (a
    temporary file renamed into place; one PUT on object storage).

    A file whose content is already exactly this is left untouched (a rerun that reuses every
    node rewrites nothing on disk); a file of that name lfgraph did not write is never
    overwritten (:class:`lfgraph.store.ownership.NotOwned`).
    """
    if not isinstance(workdir, (str, os.PathLike)):  # a workdir on object storage
        from lfgraph.store.remote_workdir import write_remote_text

        return write_remote_text(workdir, name, text)
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    path = workdir / name
    from lfgraph.store.ownership import check_workdir_file, record_workdir_file

    check_workdir_file(workdir, name)  # a user's file is never overwritten
    record_workdir_file(workdir, name)
    try:
        if path.is_file() and path.read_bytes() == text.encode("utf-8"):
            return path
    except OSError:
        pass  # unreadable: rewrite it below
    tmp = workdir / f".{name}.{os.getpid()}~"
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_dict(plan, results, *, wall: float, rows: list[Mapping[str, Any]] | None = None,
                 csv_path: Path | None = None) -> dict[str, Any]:
    """The run's summary as JSON-ready data (``lfgraph run --json``).

    Keys: ``pipeline``, ``workdir``, ``wall_seconds``, ``counts`` (per status), ``captures``
    (per capture: ``status`` and its ``nodes`` with status, seconds, error and store), ``results``
    (the rows of ``results.csv``, NaN as ``null``) and ``results_csv``.
    """
    from collections import Counter

    counts = Counter(r.status for r in results)
    captures: dict[str, Any] = {}
    for r in results:
        entry = captures.setdefault(r.capture, {"status": "ok", "nodes": {}})
        task = plan.tasks.get((r.capture, r.node))
        entry["nodes"][r.node] = {"status": r.status, "seconds": round(r.seconds, 4), "error": r.error or None,
                                  "store": str(task.store) if task and task.persist else None}
        if r.status in (FAILED, SKIPPED):
            entry["status"] = "failed"
    return {
        "pipeline": str(plan.pipeline_file),
        "workdir": str(plan.workdir),
        "wall_seconds": round(wall, 3),
        "counts": {k: counts.get(k, 0) for k in STATUSES},
        "captures": captures,
        "results": [{k: _json_value(v) for k, v in row.items()} for row in (rows or [])],
        "results_csv": str(csv_path) if csv_path else None,
    }
