"""``lfgraph run --profile``: per node, its wall time split into kernel / read / write / other.

The figures are the run's own (:mod:`lfgraph.core.profiling`: timers around the stage's
``run``, every input store opened and chunk read, and the store written), carried back in each
:class:`~lfgraph.run.outcomes.NodeResult`. Printed as a table after the summary, written to
``{workdir}/profile.csv`` and, with ``--json``, listed under ``profile``.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from lfgraph.core.profiling import PARTS
from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, NodeResult

PROFILE_CSV = "profile.csv"
COLUMNS = ("capture", "node", "status", "wall_s", *(f"{p}_s" for p in PARTS))


def profile_rows(results: list[NodeResult]) -> list[dict[str, Any]]:
    """One row per node that ran (computed, reused or failed), in the run's order.

    Parameters
    ----------
    results : list of NodeResult
        What the run returned.

    Returns
    -------
    list of dict
        ``capture, node, status, wall_s`` and ``kernel_s, read_s, write_s, other_s`` (seconds;
        the four sum to ``wall_s``). A reused node's time is all ``other`` (the reuse decision).
    """
    rows = []
    for r in results:
        if r.profile is None:  # blocked (skipped, or its configuration in error): it did not run
            continue
        rows.append({"capture": r.capture, "node": r.node, "status": r.status, "wall_s": r.seconds,
                     **{f"{p}_s": r.profile[p] for p in PARTS}})
    return rows


def format_profile_csv(rows: list[dict[str, Any]]) -> str:
    """The rows as CSV text (seconds to the microsecond)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: f"{v:.6f}" if isinstance(v, float) else v for k, v in row.items()})
    return buf.getvalue()


def format_profile(rows: list[dict[str, Any]]) -> str:
    """The table printed at the end of a run: seconds per part and its share of the node's wall,
    then the totals over the computed nodes."""
    if not rows:
        return "profile: no node ran"
    names = [f"{r['capture']}/{r['node']}" for r in rows]
    width = max(len("node"), *map(len, names))
    head = f"{'node'.ljust(width)}  {'status':<8}{'wall s':>9}" + "".join(f"{p:>15}" for p in PARTS)
    lines = ["profile (seconds, share of the node's wall):", head]
    for name, r in zip(names, rows):
        lines.append(f"{name.ljust(width)}  {r['status']:<8}{r['wall_s']:9.3f}" + "".join(
            _part(r[f"{p}_s"], r["wall_s"]) for p in PARTS))
    done = [r for r in rows if r["status"] in (COMPUTED, FAILED)]
    if done:
        wall = sum(r["wall_s"] for r in done)
        lines.append(f"{'computed/failed'.ljust(width)}  {len(done):<8}{wall:9.3f}" + "".join(
            _part(sum(r[f"{p}_s"] for r in done), wall) for p in PARTS))
    reused = sum(r["status"] == REUSED for r in rows)
    if reused:
        lines.append(f"{reused} node(s) reused: their time is the reuse decision (every chunk's checksum), "
                     "counted as other")
    return "\n".join(lines)


def _part(seconds: float, wall: float) -> str:
    share = f"{100 * seconds / wall:3.0f}%" if wall > 0 else "  - "
    return f"{seconds:9.3f} {share}"


def write_profile_csv(workdir, rows: list[dict[str, Any]]):
    """Write ``{workdir}/profile.csv`` (refusing a file there that lfgraph did not write)."""
    from lfgraph.run.results import write_workdir_file

    return write_workdir_file(workdir, PROFILE_CSV, format_profile_csv(rows))
