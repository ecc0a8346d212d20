"""The one-screen summary printed after a run."""

from __future__ import annotations

from collections import Counter

from lfgraph.execute import COMPUTED, FAILED, REUSED, SKIPPED, NodeResult


def format_summary(results: list[NodeResult], *, wall: float) -> str:
    """Per capture and node: status and seconds; then totals and wall time; then errors."""
    captures = list(dict.fromkeys(r.capture for r in results))
    nodes = list(dict.fromkeys(r.node for r in results))
    by_key = {(r.capture, r.node): r for r in results}
    width = max([len("capture")] + [len(c) for c in captures])
    cells = {n: max(len(n), 14) for n in nodes}
    lines = ["capture".ljust(width) + "  " + "  ".join(n.ljust(cells[n]) for n in nodes)]
    for c in captures:
        row = []
        for n in nodes:
            r = by_key.get((c, n))
            text = "" if r is None else (f"{r.status} {r.seconds:.2f}s" if r.status in (COMPUTED, FAILED) else r.status)
            row.append(text.ljust(cells[n]))
        lines.append(c.ljust(width) + "  " + "  ".join(row))
    counts = Counter(r.status for r in results)
    failed_captures = sorted({r.capture for r in results if r.status == FAILED})
    lines.append(
        f"{counts[COMPUTED]} computed, {counts[REUSED]} reused, {counts[FAILED]} failed, "
        f"{counts[SKIPPED]} skipped; {len(captures) - len(failed_captures)}/{len(captures)} captures ok; "
        f"wall time {wall:.2f} s"
    )
    for r in results:
        if r.status == FAILED:
            lines.append(f"FAILED {r.capture}/{r.node}: {r.error}")
    return "\n".join(lines)
