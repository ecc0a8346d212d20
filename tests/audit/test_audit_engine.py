"""Audit (issue 2, engine "Must show"): caching granularity and bad pipeline config through
``lfgraph run``, on real built-in stages (synthetic scenes: no data files needed).

What the existing tests leave open and these assert:

* caching: a param edit recomputes only that stage and its dependents — a *sibling* branch that
  does not depend on the edited stage is reused (the toy pipeline of tests/engine has no such
  branch), reused stores are not rewritten on disk, and a catalog edit of one capture leaves the
  other capture's stores alone;
* config errors through ``lfgraph run`` (not only ``validate``/``compile_pipeline``): exit code
  2, ``file:line:col`` pointing at the offending line, did-you-mean, and the earlier complete
  stores untouched (attrs and files), nothing new written.
"""

from __future__ import annotations

import re
import shutil
import warnings
from pathlib import Path

import pytest

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.run.execute import run_plan
from lfgraph.run.outcomes import COMPUTED, REUSED
from lfgraph.plugins.loading import load_plugins
from lfgraph.store.stores import is_complete, read_attrs

SCENE = """  {name}:
    driver: synthetic-scene
    args: {{seed: {seed}, views: 7, size: [48, 72],
            objects: [{{name: near, alpha: 0.8, rect: [6, 42, 4, 34]}},
                      {{name: far, alpha: -0.6, rect: [6, 42, 38, 68]}}]}}
"""

PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  stack:
    plugin: focal-stack
    inputs: {lf: source}
    params: {alpha: [-1, 0, 1]}
  search:
    plugin: alpha-search
    inputs: {lf: source}
    params: {alpha: {start: -1.5, stop: 1.5, step: 0.3}}
  biqa:
    plugin: biqa
    inputs: {images: search}
"""

NODES = ("source", "stack", "search", "biqa")
CAPTURES = ("scene-a", "scene-b")


@pytest.fixture(scope="module")
def registry():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_plugins().registry


def _write_catalog(proj: Path, seeds=(0, 1)) -> None:
    text = "captures:\n" + "".join(SCENE.format(name=n, seed=s) for n, s in zip(CAPTURES, seeds))
    (proj / "catalog.yaml").write_text(text)


@pytest.fixture
def project(tmp_path):
    _write_catalog(tmp_path)
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    return tmp_path


@pytest.fixture(scope="module")
def ran_project(tmp_path_factory):
    """A project after one successful run (shared; tests work on copies of it)."""
    proj = tmp_path_factory.mktemp("ran")
    _write_catalog(proj)
    (proj / "pipeline.yaml").write_text(PIPELINE)
    assert main(["run", str(proj / "pipeline.yaml"), "--no-progress"]) == 0
    return proj


def _cli(pipeline: Path, capsys, *extra):
    code = main(["run", str(pipeline), "--no-progress", *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def _snapshot(work: Path) -> dict:
    """Every file under the workdir with its (size, mtime_ns), and every store's root attrs."""
    files = {p.relative_to(work): (p.stat().st_size, p.stat().st_mtime_ns) for p in work.rglob("*") if p.is_file()}
    attrs = {p.relative_to(work): read_attrs(p) for p in work.glob("*/*.zarr")}
    return {"files": files, "attrs": attrs}


def _statuses(proj: Path, registry) -> dict:
    results = run_plan(compile_pipeline(proj / "pipeline.yaml", registry), progress=False)
    return {(r.capture, r.node): r.status for r in results}


def _store_files(work: Path, capture: str, node: str) -> dict:
    root = work / capture / f"{node}.zarr"
    return {p.relative_to(root): p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


def test_param_edit_recomputes_only_that_stage_and_its_dependents_not_a_sibling(project, registry, capsys):
    work = project / "work"
    code, out, err = _cli(project / "pipeline.yaml", capsys)
    assert code == 0, out + err
    assert "8 computed, 0 reused, 0 failed" in out
    before = _snapshot(work)
    code, out, _ = _cli(project / "pipeline.yaml", capsys)
    assert code == 0 and "0 computed, 8 reused, 0 failed" in out  # the summary says so
    assert _snapshot(work) == before  # nothing changed: the rerun rewrote nothing on disk

    # edit one stage's params: search and its dependent biqa recompute; source and the sibling
    # branch `stack` (which does not depend on search) are reused and not rewritten
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text().replace("step: 0.3}", "step: 0.25}"))
    stack_files = {c: _store_files(work, c, "stack") for c in CAPTURES}
    s = _statuses(project, registry)
    for cap in CAPTURES:
        assert s[(cap, "source")] == REUSED and s[(cap, "stack")] == REUSED, s
        assert s[(cap, "search")] == COMPUTED and s[(cap, "biqa")] == COMPUTED, s
        assert _store_files(work, cap, "stack") == stack_files[cap], f"{cap}/stack was rewritten"
        assert read_attrs(work / cap / "stack.zarr") == before["attrs"][Path(cap) / "stack.zarr"]

    # edit one capture's catalog entry: only that capture recomputes
    _write_catalog(project, seeds=(0, 7))
    s = _statuses(project, registry)
    assert all(s[("scene-a", n)] == REUSED for n in NODES), s
    assert all(s[("scene-b", n)] == COMPUTED for n in NODES), s


HEAD = "catalog: catalog.yaml\nworkdir: work\nstages:\n"
SEARCH = "  search:\n    plugin: alpha-search\n    inputs: {lf: source}\n"

BAD = {
    "unknown plugin": (
        HEAD + "  search:\n    plugin: alpha-serch\n    inputs: {lf: source}\n",
        "alpha-serch",
        r"stages\.search\.plugin: unknown plugin 'alpha-serch'; did you mean 'alpha-search'\?"),
    "bad param type": (
        HEAD + SEARCH + "    params: {refine_step: lots}\n",
        "refine_step",
        r"stages\.search\.params\.refine_step: .*valid number"),
    "unknown param": (
        HEAD + SEARCH + "    params: {refine_stpe: 0.01}\n",
        "refine_stpe",
        r"stages\.search\.params\.refine_stpe: unknown key 'refine_stpe'; did you mean 'refine_step'\?"),
    "cycle": (
        HEAD + "  a:\n    plugin: focal-stack\n    inputs: {lf: b}\n"
               "  b:\n    plugin: focal-stack\n    inputs: {lf: a}\n",
        "inputs: {lf: ",
        r"stages\.[ab]\.inputs: cycle"),
    "dangling input": (
        HEAD + "  search:\n    plugin: alpha-search\n    inputs: {lf: sorce}\n",
        "sorce",
        r"stages\.search\.inputs\.lf: unknown node 'sorce'; did you mean 'source'\?"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_config_error_through_run_exits_2_with_position_and_touches_nothing(ran_project, tmp_path, capsys, case):
    project = tmp_path / "proj"
    shutil.copytree(ran_project, project)
    capsys.readouterr()
    work = project / "work"
    before = _snapshot(work)
    text, token, message = BAD[case]
    bad = project / "bad.yaml"
    bad.write_text(text)
    lines = [i + 1 for i, line in enumerate(text.splitlines()) if token in line]
    code, out, err = _cli(bad, capsys, "--workdir", str(work))
    assert code == 2, out + err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    hit = [e for e in errors if re.search(message, e)]
    assert hit, err
    m = re.search(r"bad\.yaml:(\d+):(\d+) ", hit[0])
    assert m, hit[0]
    assert int(m.group(1)) in lines, (hit[0], lines)  # file:line points at the offending line
    assert "nothing was run" in err
    assert _snapshot(work) == before  # earlier complete stores untouched, nothing new written
    for cap in CAPTURES:
        for node in NODES:
            assert is_complete(work / cap / f"{node}.zarr")
