"""The end-of-run summary stays one readable screen, however many captures and nodes."""

from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, SKIPPED, NodeResult
from lfgraph.run.summary import MAX_FAILURES, MAX_ROWS, format_summary


def _results(n_captures, n_nodes, *, failing=(), seconds=1.5, node="node"):
    out = []
    for c in range(n_captures):
        broken = False
        for n in range(n_nodes):
            if broken:
                status, error = SKIPPED, "upstream failed"
            elif (c, n) in failing:
                status, error, broken = FAILED, "ValueError: cap/raw.png: truncated\nsecond line", True
            else:
                status, error = (COMPUTED if (c + n) % 2 else REUSED), ""
            out.append(NodeResult(f"capture-{c:03d}", f"{node}-{n}", status, seconds if status != SKIPPED else 0.0,
                                  "w", error))
    return out


def test_small_run_is_an_aligned_grid():
    results = _results(2, 3, seconds=123.456)
    text = format_summary(results, wall=2.5, width=100)
    lines = text.splitlines()
    assert lines[0].split() == ["capture", "node-0", "node-1", "node-2"]
    # every column starts where its header does, even for cells wider than the header
    starts = [lines[0].index(h) for h in ("node-0", "node-1", "node-2")]
    for row in lines[1:3]:
        for start in starts:
            assert row[start - 2:start] == "  " and row[start] != " ", (row, start)
    assert "computed 123.46s" in text
    assert lines[-1] == "3 computed, 3 reused, 0 failed, 0 skipped; 2/2 captures ok; wall time 2.50 s"


def test_many_nodes_few_captures_is_transposed():
    text = format_summary(_results(3, 12), wall=1.0, width=100)
    lines = text.splitlines()
    assert lines[0].split() == ["node", "capture-000", "capture-001", "capture-002"]
    assert len(lines) == 12 + 2 and max(map(len, lines)) <= 100


def test_many_captures_and_nodes_fit_one_screen_and_keep_the_failures():
    failing = {(c, 1) for c in range(0, 300, 10)}  # 30 failing captures of 300
    results = _results(300, 25, failing=failing, node="a-rather-long-node-name")
    text = format_summary(results, wall=12.0, width=100)
    lines = text.splitlines()
    assert len(lines) <= 2 * MAX_ROWS + MAX_FAILURES + 8, len(lines)
    assert max(map(len, lines)) <= 100
    assert "300 captures × 25 nodes" in lines[0]
    total = [line for line in lines if "captures ok" in line]
    assert total and "270/300 captures ok" in total[0] and "30 failed" in total[0]
    failed = [line for line in lines if line.startswith("FAILED ")]
    assert len(failed) == MAX_FAILURES
    assert failed[0] == "FAILED capture-000/a-rather-long-node-name-1: ValueError: cap/raw.png: truncated | second line"
    assert "… and 22 more failed node(s)" in text and "-v" in text
    assert any("more captures, all ok" in line for line in lines)
    per_node = [line for line in lines if line.startswith("  a-rather-long-node-name-")]
    assert len(per_node) == MAX_ROWS and "… and 9 more nodes" in text


def test_long_error_is_one_line():
    results = [NodeResult("c", "n", FAILED, 0.1, "w", "x" * 5000 + "\nmore")]
    (line,) = [line for line in format_summary(results, wall=0.1).splitlines() if line.startswith("FAILED")]
    assert len(line) < 450 and line.endswith("…")
