"""What ``lfgraph inspect WORKDIR`` reads of a last run's ``results.csv`` (no run needed): the
``status`` column as :func:`lfgraph.run.results.gather_rows` writes it."""

from lfgraph.run.results import format_csv
from lfgraph.run.workdir_scan import last_failures


def test_every_failed_or_skipped_node_of_a_status_is_found_with_its_whole_error(tmp_path):
    status = "; ".join(["stack failed: ValueError: a; b: c", "depth skipped: upstream 'stack' failed"])
    rows = [{"capture": "cap-a", "roi": "obj1", "status": status}, {"capture": "cap-b", "roi": "", "status": "ok"}]
    (tmp_path / "results.csv").write_text(format_csv(rows))
    assert last_failures(tmp_path) == {
        ("cap-a", "stack"): "failed in the last run: ValueError: a; b: c",
        ("cap-a", "depth"): "skipped in the last run: upstream 'stack' failed",
    }


def test_no_results_file_names_no_failure(tmp_path):
    assert last_failures(tmp_path) == {}
