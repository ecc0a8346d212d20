"""The one-screen summary printed after a run.

Small runs get a grid of status and seconds per capture (rows) and node (columns). When that
grid would not fit the screen (too wide, or too many rows), it is transposed if that fits, and
otherwise replaced by one line per node and one line per capture with counts and seconds, where
captures whose every node went fine are folded into one line once there are many. Failure
lines are capped too; every line is one line, whatever the error text.
"""

from __future__ import annotations

import shutil
from collections import Counter

from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, SKIPPED, STATUSES, NodeResult

#: Most table rows (captures or nodes) and failure lines printed; the rest is folded.
MAX_ROWS = 16
MAX_FAILURES = 8
MAX_ERROR_CHARS = 400


def format_summary(results: list[NodeResult], *, wall: float, width: int | None = None,
                   max_rows: int = MAX_ROWS, max_failures: int = MAX_FAILURES) -> str:
    """Per capture and node: status and seconds; then totals and wall time; then errors.

    Parameters
    ----------
    results : list of NodeResult
        One per (capture, node).
    wall : float
        Wall time of the run, in seconds.
    width : int, keyword-only, optional
        Screen width in characters; default the terminal's (100 when not a terminal).
    max_rows, max_failures : int, keyword-only
        Fold the table beyond this many rows and the failure list beyond this many lines.
    """
    if width is None:
        width = shutil.get_terminal_size((100, 24)).columns
    width = max(width, 40)
    captures = list(dict.fromkeys(r.capture for r in results))
    nodes = list(dict.fromkeys(r.node for r in results))
    by_key = {(r.capture, r.node): r for r in results}

    lines = _grid(captures, nodes, lambda c, n: by_key.get((c, n)), "capture", width, max_rows)
    if lines is None:  # transposed: nodes as rows
        lines = _grid(nodes, captures, lambda n, c: by_key.get((c, n)), "node", width, max_rows)
    if lines is None:
        lines = _compact(results, captures, nodes, max_rows)

    counts = Counter(r.status for r in results)
    failed_captures = {r.capture for r in results if r.status == FAILED}
    lines.append(
        f"{counts[COMPUTED]} computed, {counts[REUSED]} reused, {counts[FAILED]} failed, "
        f"{counts[SKIPPED]} skipped; {len(captures) - len(failed_captures)}/{len(captures)} captures ok; "
        f"wall time {wall:.2f} s"
    )
    failures = [r for r in results if r.status == FAILED]
    for r in failures[:max_failures]:
        lines.append(f"FAILED {r.capture}/{r.node}: {one_line(r.error)}")
    for r in [r for r in results if r.retries][:max_failures]:
        lines.append(f"RETRIED {r.capture}/{r.node}: its dask worker died {r.retries}× while it held the task; "
                     f"recomputed on {r.worker or 'another worker'} ({r.status})")
    if len(failures) > max_failures:
        names = one_line(", ".join(sorted({r.node for r in failures[max_failures:]})), 120)
        lines.append(f"… and {len(failures) - max_failures} more failed node(s) ({names}); "
                     "run with -v for every traceback")
    return "\n".join(lines)


def one_line(text: str, limit: int = MAX_ERROR_CHARS) -> str:
    """An error message on one line (its lines joined by ' | '), at most ``limit`` characters."""
    text = " | ".join(part.strip() for part in str(text).splitlines() if part.strip())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _cell(r: NodeResult | None) -> str:
    if r is None:
        return ""
    return f"{r.status} {r.seconds:.2f}s" if r.status in (COMPUTED, FAILED) else r.status


def _grid(rows: list[str], cols: list[str], get, corner: str, width: int, max_rows: int) -> list[str] | None:
    """A status grid, or ``None`` when it would not fit ``width`` × ``max_rows``."""
    if len(rows) > max_rows:
        return None
    first = max([len(corner)] + [len(r) for r in rows])
    cells = {c: max([len(c)] + [len(_cell(get(r, c))) for r in rows]) for c in cols}
    if first + sum(2 + w for w in cells.values()) > width:
        return None
    lines = [(corner.ljust(first) + "".join("  " + c.ljust(cells[c]) for c in cols)).rstrip()]
    for r in rows:
        lines.append((r.ljust(first) + "".join("  " + _cell(get(r, c)).ljust(cells[c]) for c in cols)).rstrip())
    return lines


def _counts(results: list[NodeResult]) -> str:
    counts = Counter(r.status for r in results)
    seconds = sum(r.seconds for r in results)
    text = ", ".join(f"{counts[s]} {s}" for s in STATUSES if counts[s])
    return f"{text}; node time {seconds:.2f} s"


def _compact(results: list[NodeResult], captures: list[str], nodes: list[str], max_rows: int) -> list[str]:
    """One line per node and per capture (captures all fine are folded when many)."""
    by_node = {n: [r for r in results if r.node == n] for n in nodes}
    by_capture = {c: [r for r in results if r.capture == c] for c in captures}
    lines = [f"{len(captures)} captures × {len(nodes)} nodes", "per node:"]
    shown_nodes = nodes[:max_rows]
    name_w = max(len(n) for n in shown_nodes)
    lines += [f"  {n.ljust(name_w)}  {_counts(by_node[n])}" for n in shown_nodes]
    if len(shown_nodes) < len(nodes):
        lines.append(f"  … and {len(nodes) - len(shown_nodes)} more nodes")
    troubled = [c for c in captures if any(r.status in (FAILED, SKIPPED) for r in by_capture[c])]
    fine = [c for c in captures if c not in troubled]
    lines.append("per capture:")
    room = max(max_rows // 2, 1)
    shown = troubled[:room] + fine[: max(room - len(troubled), 0)]
    shown = [c for c in captures if c in set(shown)]
    cap_w = max(len(c) for c in shown) if shown else 0
    lines += [f"  {c.ljust(cap_w)}  {_counts(by_capture[c])}" for c in shown]
    hidden_fine = [c for c in fine if c not in shown]
    hidden_troubled = [c for c in troubled if c not in shown]
    if hidden_fine:
        lines.append(f"  … and {len(hidden_fine)} more captures, all ok: "
                     f"{_counts([r for c in hidden_fine for r in by_capture[c]])}")
    if hidden_troubled:
        lines.append(f"  … and {len(hidden_troubled)} more captures with failures")
    return lines
