"""Group nodes in ``results.csv`` and ``lfgraph run --json``: rows after the captures', the group's
``_groups/{group}`` in the ``capture`` column, its table's figures and its status.

A real run: the synthetic-scene reader (each capture's two objects at α set in the catalog) →
``alpha-search`` per capture → a group stage (a third-party plugin installed for the test) that
tabulates each member's α per object. The truths are the catalog's α and what the run returned.
"""

from __future__ import annotations

import csv
import json
import textwrap

import pytest

from lfgraph.cli import main
from lfgraph.store.stores import read_attrs

TABLE_PLUGIN = textwrap.dedent('''
    import numpy as np
    import xarray as xr

    from lfgraph import Stage, hookimpl


    class MemberAlphas(Stage):
        id = "member-alphas"
        description = "each member's refined alpha per ROI"
        inputs = ("search",)
        metadata_keys = ()
        group_stage = True

        def run(self, inputs, params, ctx):
            members = list(inputs["search"])
            rois = [str(r) for r in inputs["search"][members[0]]["roi"].values]
            alpha = [[float(inputs["search"][m]["alpha_refined"].sel(roi=r)) for r in rois] for m in members]
            return xr.Dataset({"alpha": (("member", "object"), np.array(alpha))},
                              coords={"member": members, "object": rois})

        def table(self, ds, ctx):
            return {m: {f"alpha.{o}": float(ds["alpha"].sel(member=m, object=o)) for o in ds["object"].values}
                    for m in ds["member"].values}


    @hookimpl
    def lfgraph_register_stages(register):
        register(MemberAlphas)
''')

#: capture → (α of the near object, α of the far one): the scene's truth
ALPHAS = {"scene-a": (0.8, -0.6), "scene-b": (0.4, -0.2), "scene-c": (-0.8, 0.6)}
GRID = "{start: -1.2, stop: 1.2, step: 0.2}"


def catalog(fail: str = "") -> str:
    lines = ["captures:"]
    for i, (name, (near, far)) in enumerate(ALPHAS.items()):
        driver = "view-folder" if name == fail else "synthetic-scene"
        args = ('{path: does-not-exist, pattern: "v_{row}_{col}.png"}' if name == fail else
                f"{{seed: {i + 1}, views: 5, size: [40, 64], objects: [{{name: near, alpha: {near}, "
                f"rect: [6, 34, 4, 30]}}, {{name: far, alpha: {far}, rect: [6, 34, 34, 60]}}]}}")
        lines.append(f"  {name}: {{driver: {driver}, args: {args}}}")
    return "\n".join(lines) + "\n"


PIPELINE = f"""\
catalog: catalog.yaml
workdir: work
groups:
  scenes: {{glob: "scene-*"}}
stages:
  search: {{plugin: alpha-search, inputs: {{lf: source}}, params: {{alpha: {GRID}}}}}
  alphas: {{plugin: member-alphas, group: scenes, inputs: {{search: search}}}}
"""


@pytest.fixture
def project(tmp_path, install_plugin, monkeypatch):
    install_plugin("tableplug", {"tableplug": "tableplug"}, {"tableplug": TABLE_PLUGIN})
    (tmp_path / "catalog.yaml").write_text(catalog())
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run_json(capsys) -> tuple[int, dict]:
    code = main(["run", "pipeline.yaml", "--no-progress", "--json"])
    return code, json.loads(capsys.readouterr().out)


def read_rows(project) -> list[dict]:
    with (project / "work" / "results.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_group_rows_follow_the_captures_with_their_alphas_status_and_store(project, capsys):
    code, summary = run_json(capsys)
    assert code == 0
    rows = read_rows(project)
    captures = [r for r in rows if not r["capture"].startswith("_groups/")]
    groups = [r for r in rows if r["capture"].startswith("_groups/")]
    # the capture rows as before: first, one per capture × ROI, the search's α the scene's own
    assert rows[: len(captures)] == captures
    assert [(r["capture"], r["roi"]) for r in captures] == [(c, o) for c in ALPHAS for o in ("near", "far")]
    for r in captures:
        truth = ALPHAS[r["capture"]][0 if r["roi"] == "near" else 1]
        assert float(r["search.alpha_refined"]) == pytest.approx(truth, abs=0.05)
        assert r["alphas.alpha.near"] == ""  # a group's column is empty in a capture's row
    # the group's rows: one per member (the group stage's table), every member's α per object
    assert [(r["capture"], r["roi"], r["status"]) for r in groups] == [("_groups/scenes", c, "ok") for c in ALPHAS]
    for r in groups:
        near, far = ALPHAS[r["roi"]]
        assert float(r["alphas.alpha.near"]) == pytest.approx(near, abs=0.05)
        assert float(r["alphas.alpha.far"]) == pytest.approx(far, abs=0.05)
        assert r["search.alpha_refined"] == ""
    # {workdir}/{capture}/{node}.zarr is the group node's store
    store = project / "work" / groups[0]["capture"] / "alphas.zarr"
    assert read_attrs(store)["lfgraph:group"] == "scenes"
    # --json: the same rows (numbers, not text) and the group node's status and store
    assert [(r["capture"], r["roi"]) for r in summary["results"]] == [(r["capture"], r["roi"]) for r in rows]
    assert summary["results"][-1]["alphas.alpha.far"] == pytest.approx(ALPHAS["scene-c"][1], abs=0.05)
    node = summary["captures"]["_groups/scenes"]["nodes"]["alphas"]
    assert node["status"] == "computed" and node["store"] == str(store)
    # a rerun reuses every node and writes the same rows
    text = (project / "work" / "results.csv").read_text()
    code, summary = run_json(capsys)
    assert code == 0 and summary["captures"]["_groups/scenes"]["nodes"]["alphas"]["status"] == "reused"
    assert (project / "work" / "results.csv").read_text() == text


def test_a_failing_member_gives_the_group_row_a_skipped_status_naming_it(project, capsys):
    (project / "catalog.yaml").write_text(catalog(fail="scene-b"))
    code, summary = run_json(capsys)
    assert code == 1
    rows = read_rows(project)
    group = [r for r in rows if r["capture"] == "_groups/scenes"]
    assert len(group) == 1 and group[0]["roi"] == ""  # no table: one row
    assert group[0]["status"] == "alphas skipped: upstream scene-b/search skipped"
    assert summary["captures"]["_groups/scenes"]["nodes"]["alphas"]["status"] == "skipped"
    assert not (project / "work" / "_groups" / "scenes" / "alphas.zarr").exists()
    failed = [r for r in rows if r["capture"] == "scene-b"]
    assert len(failed) == 1 and failed[0]["status"].startswith("source failed: ")
    assert [r["status"] for r in rows if r["capture"] in ("scene-a", "scene-c")] == ["ok"] * 4
    # lfgraph inspect WORKDIR reads the group node's failure back under its task key
    from lfgraph.run.workdir_scan import last_failures

    assert last_failures(project / "work")[("_groups/scenes", "alphas")] == (
        "skipped in the last run: upstream scene-b/search skipped")
