"""``html-report`` over a group: one page for a depth sweep — each member's card (its central view,
sharpness curves and the α it found) and the group node's results (the depth calibration) — from
a real run, opened in real headless Chromium.

The truth: the catalog's scene (each member's board at the α a thin-lens model gives for its
distance) and the stores the run wrote, read with plain xarray.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main

from browser import is_blank, open_offline

#: member → its distance (mm); the board's α follows α(z) = A − B / (z − Z0) (α 0.4, 0.5, 0.6)
DISTANCES = {"sweep-269": 268.8, "sweep-319": 318.8, "sweep-394": 393.8}
A, B, Z0 = 1.0, 150.0, 18.8
ALPHA = {m: A - B / (z - Z0) for m, z in DISTANCES.items()}
GRID = "{start: -1.2, stop: 1.2, step: 0.1}"


def catalog() -> str:
    lines = ["sources:"]
    for i, (name, z) in enumerate(DISTANCES.items()):
        lines.append(f"  {name}: {{driver: synthetic-scene, metadata: {{distance_mm: {z}}}, args: {{seed: {i + 1}, "
                     f"views: 5, size: [48, 64], objects: [{{name: board, alpha: {ALPHA[name]:.6f}, "
                     f"rect: [8, 40, 10, 54]}}], background: {{alpha: -1.0}}}}}}")
    return "\n".join(lines) + "\n"


PIPELINE = f"""\
catalog: catalog.yaml
workdir: work
groups:
  sweep: {{glob: "sweep-*", kind: depth-sweep}}
stages:
  search: {{plugin: alpha-search, inputs: {{lf: source}}, params: {{alpha: {GRID}}}}}
  depth-cal: {{plugin: depth-calibration, group: sweep, inputs: {{search: search}}, params: {{z0_mm: {Z0}}}}}
  report:
    plugin: html-report
    group: sweep
    inputs: {{lf: source, search: search, depth: depth-cal}}
    params: {{title: Sweep}}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("group-report")
    (root / "catalog.yaml").write_text(catalog())
    (root / "pipeline.yaml").write_text(PIPELINE)
    assert main(["run", str(root / "pipeline.yaml"), "--no-progress"]) == 0
    return root


def test_one_page_for_the_group_with_each_members_card_and_the_groups_results(run_dir):
    page_file = run_dir / "work" / "_groups" / "sweep" / "report.files" / "report.html"
    page = page_file.read_text()
    report = xr.open_zarr(run_dir / "work" / "_groups" / "sweep" / "report.zarr")
    assert report.attrs["report"] == str(page_file)
    assert list(report["sections"].values)[0] == "group: sweep"
    assert [s for s in report["sections"].values if s.startswith("card: ")] == [f"card: {m}" for m in DISTANCES]
    assert "<title>Sweep — group sweep</title>" in page
    assert "3 members: " + ", ".join(DISTANCES) in page
    cards = [m.start() for m in re.finditer(r"<section class='card'><h2>", page)]
    assert len(cards) == 3
    for member, start in zip(DISTANCES, cards):
        assert page[start:].startswith(f"<section class='card'><h2>{member}</h2>")
        found = float(xr.open_zarr(run_dir / "work" / member / "search.zarr")["alpha_refined"].sel(roi="board"))
        assert found == pytest.approx(ALPHA[member], abs=0.05)  # the scene's own α
        card = page[start: page.index("</section>", start)]
        assert f"<b>board</b> refocused at α = {found:+.3f} (truth {ALPHA[member]:+.3f})" in card
    # the overview: every member's α in one table, before the cards
    head = page[: cards[0]]
    for member in DISTANCES:
        found = float(xr.open_zarr(run_dir / "work" / member / "search.zarr")["alpha_refined"].sel(roi="board"))
        assert re.search(rf"<td>{member}</td><td>{re.escape(f'{found:+.4g}')} \(", head), member
    # the group node's results: the depth calibration's per-capture table, its fitted model
    depth = xr.open_zarr(run_dir / "work" / "_groups" / "sweep" / "depth-cal.zarr")
    assert "Results of the group sweep" in head and "depth (depth-calibration)" in head
    section = head[head.index("depth (depth-calibration)"):]
    per_capture = section[section.index("<caption>per capture</caption>"):]
    per_capture = per_capture[: per_capture.index("</table>")]
    header = re.findall(r"<th>(.*?)</th>", per_capture)
    rows = {cells[0]: dict(zip(header, cells)) for cells in
            (re.findall(r"<td>(.*?)</td>", r) for r in re.findall(r"<tr><td>.*?</tr>", per_capture))}
    assert list(rows) == list(DISTANCES)
    for member, row in rows.items():
        assert float(row["distance_mm"]) == pytest.approx(DISTANCES[member])  # the member's metadata
        assert float(row["alpha"]) == pytest.approx(float(depth["alpha"].sel(capture=member)), abs=1e-3)
        assert float(row["alpha_truth"]) == pytest.approx(ALPHA[member], abs=1e-3)
    a, b, z0 = (float(v) for v in depth["model_params"].values)
    assert (a, b) == pytest.approx((A, B), rel=0.1) and z0 == pytest.approx(Z0)


def test_the_group_report_in_headless_chromium(run_dir, chromium):
    path = run_dir / "work" / "_groups" / "sweep" / "report.files" / "report.html"
    page = open_offline(chromium, path, width=1100, height=900)
    assert page.problems() == []  # no console error, no remote request, every image decoded
    # per member: its central view, its sharpness plot and the board's crop
    assert page.image_count() == 3 * 3
    assert not is_blank(page.screenshot())
    headings = page.page.evaluate("() => Array.from(document.querySelectorAll('.card h2')).map(h => h.textContent)")
    assert headings == list(DISTANCES)
    # each card's ROI outline lands on the board's rectangle of its central view
    boxes = page.page.evaluate("""() => Array.from(document.querySelectorAll('.over')).map(o => {
        const img = o.querySelector('img').getBoundingClientRect(), b = o.querySelector('rect').getBoundingClientRect();
        return [(b.left - img.left) / img.width, (b.top - img.top) / img.height,
                (b.right - img.left) / img.width, (b.bottom - img.top) / img.height];
    })""")
    assert len(boxes) == 3
    for member, box in zip(DISTANCES, boxes):  # the search's ROI: the board's rectangle, its edges trimmed
        y0, y1, x0, x1 = (int(v) for v in xr.open_zarr(run_dir / "work" / member / "search.zarr")["roi_bounds"]
                          .sel(roi="board").values)
        assert np.abs(np.array([y0, y1, x0, x1]) - [8, 40, 10, 54]).max() <= 2
        assert box == pytest.approx([x0 / 64, y0 / 48, x1 / 64, y1 / 48], abs=0.01)


def test_a_paper_mapping_naming_no_input_is_refused(tmp_path, capsys):
    (tmp_path / "catalog.yaml").write_text(catalog())
    (tmp_path / "pipeline.yaml").write_text(PIPELINE.replace("params: {title: Sweep}",
                                                             "params: {title: Sweep, paper: {nope: table3}}"))
    assert main(["run", str(tmp_path / "pipeline.yaml"), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "html-report: params.paper names input 'nope', which is not an input" in out
    assert not (tmp_path / "work" / "_groups" / "sweep" / "report.zarr").exists()
