"""``results.csv`` and ``lfgraph run --json``: one row per capture × ROI gathered from every node."""

import csv
import json

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.run.results import format_csv
from lfgraph.plugins.stage import roi_table

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")

# Two small layered scenes with their objects' α written here (the truth), one broken capture.
CATALOG = """\
sources:
""" + "".join(f"""  scene-{i}:
    driver: synthetic-scene
    args: {{seed: {i}, views: 7, size: [48, 72],
            objects: [{{name: near, alpha: 0.8, rect: [8, 40, 6, 34]}},
                      {{name: far, alpha: -0.6, rect: [8, 40, 40, 68]}}]}}
""" for i in range(2)) + """  broken:
    driver: view-folder
    args: {path: does-not-exist, pattern: "v_{row}_{col}.png"}
"""

PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  search: {plugin: alpha-search, inputs: {lf: source}, params: {alpha: {start: -1.2, stop: 1.2, step: 0.2}}}
  biqa: {plugin: biqa, inputs: {images: search}}
"""


@pytest.fixture
def project(tmp_path):
    (tmp_path / "catalog.yaml").write_text(CATALOG)
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    return tmp_path


def read_csv(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_run_writes_results_csv_per_capture_and_roi(project, capsys):
    code = main(["run", str(project / "pipeline.yaml"), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 1  # the broken capture failed, the others ran
    path = project / "work" / "results.csv"
    assert str(path) in out
    rows = read_csv(path)
    assert [(r["capture"], r["roi"]) for r in rows] == [
        ("scene-0", "near"), ("scene-0", "far"), ("scene-1", "near"), ("scene-1", "far"), ("broken", "")]
    truth = {"near": 0.8, "far": -0.6}
    for row in rows[:4]:
        assert row["status"] == "ok"
        assert abs(float(row["search.alpha_refined"]) - truth[row["roi"]]) < 0.05
        assert abs(float(row["search.alpha_best"]) - truth[row["roi"]]) <= 0.2 + 1e-9  # one grid step
        assert float(row["search.alpha_truth"]) == pytest.approx(truth[row["roi"]])
        for metric in ("tenengrad", "lov", "gradient", "intensity"):
            assert float(row[f"biqa.metrics.{metric}"]) > 0
    # the ROI's bounds lie inside the object's rect written above
    y0, y1, x0, x1 = (int(rows[0][f"search.roi_bounds.{b}"]) for b in ("y0", "y1", "x0", "x1"))
    assert 8 <= y0 < y1 <= 40 and 6 <= x0 < x1 <= 34
    broken = rows[4]
    assert broken["status"].startswith("source failed:") and "does-not-exist" in broken["status"]
    assert broken["search.alpha_refined"] == ""
    # the figures agree with the stores they came from
    search = xr.open_zarr(project / "work" / "scene-1" / "search.zarr")
    assert float(rows[3]["search.alpha_refined"]) == float(search["alpha_refined"].sel(roi="far"))


def test_run_json_prints_the_summary_and_rows(project, capsys):
    code = main(["run", str(project / "pipeline.yaml"), "--no-progress", "--json", "--sources", "scene-0"])
    out = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out)  # stdout is JSON and nothing else
    assert doc["counts"] == {"computed": 3, "reused": 0, "failed": 0, "skipped": 0}
    assert doc["captures"]["scene-0"]["status"] == "ok"
    assert set(doc["captures"]["scene-0"]["nodes"]) == {"source", "search", "biqa"}
    assert [r["roi"] for r in doc["results"]] == ["near", "far"]
    assert abs(doc["results"][0]["search.alpha_refined"] - 0.8) < 0.05
    assert doc["results_csv"] == str(project / "work" / "results.csv")
    # a rerun reuses everything and still reports the same rows
    assert main(["run", str(project / "pipeline.yaml"), "--no-progress", "--json", "--sources", "scene-0"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["counts"]["reused"] == 3 and again["results"] == doc["results"]


def test_roi_table_convention():
    ds = xr.Dataset(
        {"a": (("roi",), [1.0, np.nan]), "m": (("roi", "metric"), [[1.0, 2.0], [3.0, 4.0]]),
         "curve": (("roi", "alpha"), np.zeros((2, 3))), "name": (("roi",), ["x", "y"])},
        coords={"roi": ["p", "q"], "metric": ["s", "t"], "alpha": [0.0, 0.5, 1.0]})
    table = roi_table(ds)
    assert table["p"] == {"a": 1.0, "m.s": 1.0, "m.t": 2.0}  # no curve over α, no strings
    assert np.isnan(table["q"]["a"])
    text = format_csv([{"capture": "c", "roi": r, "status": "ok", **cols} for r, cols in table.items()])
    assert text.splitlines() == ["capture,roi,status,a,m.s,m.t", "c,p,ok,1.0,1.0,2.0", "c,q,ok,,3.0,4.0"]
