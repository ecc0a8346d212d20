"""Group stages through the engine: one run over a group's members, feeding per-capture stages.

The tiny stages here (a third-party plugin installed for the test) know nothing of calibration:
``toy-gather`` sums every member's mean image and lists the members; ``toy-offset`` subtracts a
group result from each capture. The truth is recomputed from the toy reader's seeds.
"""

import re
import textwrap

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.config.errors import ConfigErrors
from lfgraph.run.execute import run_plan
from lfgraph.run.graph import build_graph
from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, SKIPPED
from lfgraph.store.stores import read_attrs

GROUP_PLUGIN = textwrap.dedent('''
    import numpy as np
    import xarray as xr

    from lfgraph import Stage, hookimpl


    class Gather(Stage):
        id = "toy-gather"
        description = "sum of the members' images, and their names"
        inputs = ("images",)
        group_stage = True
        group_kinds = ("poses",)
        min_members = 2

        def run(self, inputs, params, ctx):
            members = list(inputs["images"])
            assert members == list(ctx.members)
            total = sum(inputs["images"][m]["image"].values for m in members)
            return xr.Dataset({"total": (("y", "x", "channel"), total),
                               "names": ("pose", np.array(members, dtype=object))},
                              coords={"pose": members}, attrs={"group": ctx.group})


    class Offset(Stage):
        id = "toy-offset"
        description = "a capture's mean image less a group's total"
        inputs = ("image", "reference")

        def run(self, inputs, params, ctx):
            return xr.Dataset({"image": inputs["image"]["image"] - inputs["reference"]["total"]})


    @hookimpl
    def lfgraph_register_stages(register):
        register(Gather)
        register(Offset)
''')

CATALOG = """\
captures:
  scene-a: {driver: toy-ramp, args: {seed: 11}, metadata: {role: scene}}
  scene-b: {driver: toy-ramp, args: {seed: 12}, metadata: {role: scene}}
  cal-1: {driver: toy-ramp, args: {seed: 21}}
  cal-2: {driver: toy-ramp, args: {seed: 22}}
  cal-3: {driver: toy-ramp, args: {seed: 23}}
  other: {driver: toy-ramp, args: {seed: 99}}
"""

PIPELINE = """\
catalog: catalog.yaml
workdir: work
groups:
  poses: {glob: "cal-*", kind: poses}
  scenes: {metadata: {role: scene}}
stages:
  mean:
    plugin: toy-mean
    inputs: {lf: source}
  gather:
    plugin: toy-gather
    group: poses
    inputs: {images: mean}
  offset:
    plugin: toy-offset
    members_of: scenes
    inputs: {image: mean, reference: gather}
"""


def mean_image(seed):
    lf = np.random.default_rng(seed).random((3, 3, 8, 10, 1)).astype(np.float32)
    return lf.mean((0, 1))


@pytest.fixture
def project(write_project, install_plugin):
    install_plugin("groupplug", {"groupplug": "groupplug"}, {"groupplug": GROUP_PLUGIN})
    return write_project(CATALOG, PIPELINE)


@pytest.fixture
def registry(project, registry):
    """The registry with the group plugin (installed by ``project`` before the plugins load)."""
    return registry


def statuses(results):
    return {(r.capture, r.node): r.status for r in results}


def test_group_node_runs_once_over_its_members_and_feeds_per_capture_nodes(project, registry):
    plan = compile_pipeline(project / "pipeline.yaml", registry)
    # without `captures:`, the selection is the groups' members ("other" is in no group)
    assert plan.captures == ["scene-a", "scene-b", "cal-1", "cal-2", "cal-3"]
    assert plan.groups.members == {"poses": ["cal-1", "cal-2", "cal-3"], "scenes": ["scene-a", "scene-b"]}
    results = run_plan(plan, progress=False)
    s = statuses(results)
    assert set(s.values()) == {COMPUTED}
    assert [k for k in s if k[1] == "gather"] == [("_groups/poses", "gather")]
    assert sorted(c for c, n in s if n == "offset") == ["scene-a", "scene-b"]  # members_of: scenes

    store = project / "work" / "_groups" / "poses" / "gather.zarr"
    total = sum(mean_image(seed) for seed in (21, 22, 23))
    gathered = xr.open_zarr(store)
    np.testing.assert_allclose(gathered["total"].values, total, rtol=1e-5)
    assert list(gathered["pose"].values) == ["cal-1", "cal-2", "cal-3"]
    attrs = read_attrs(store)
    assert attrs["lfgraph:group"] == "poses" and attrs["lfgraph:members"] == ["cal-1", "cal-2", "cal-3"]
    assert set(attrs["lfgraph:inputs"]["images"]["store"]) == {"cal-1", "cal-2", "cal-3"}
    for name, seed in (("scene-a", 11), ("scene-b", 12)):
        out = xr.open_zarr(project / "work" / name / "offset.zarr")["image"].values
        np.testing.assert_allclose(out, mean_image(seed) - total, rtol=1e-4, atol=1e-5)


def test_everything_is_one_dask_graph(project, registry):
    plan = compile_pipeline(project / "pipeline.yaml", registry)
    graph = build_graph(plan)
    offset = graph[("scene-a", "offset")]
    keys = set(dict(offset.__dask_graph__()))
    # the per-capture node's graph reaches through the group node to every member's mean
    assert {"gather-_groups/poses", "mean-cal-1", "mean-cal-2", "mean-cal-3", "mean-scene-a"} <= keys
    assert "mean-scene-b" not in keys
    merged = {k for d in graph.values() for k in dict(d.__dask_graph__())}
    assert len(merged) == len(plan.tasks) == 5 + 5 + 1 + 2


def test_adding_a_pose_recomputes_only_the_group_node_and_its_dependents(project, registry):
    assert set(statuses(run_plan(compile_pipeline(project / "pipeline.yaml", registry), progress=False)).values()) == {COMPUTED}
    catalog = project / "catalog.yaml"
    catalog.write_text(CATALOG + "  cal-4: {driver: toy-ramp, args: {seed: 24}}\n")
    s = statuses(run_plan(compile_pipeline(project / "pipeline.yaml", registry), progress=False))
    computed = sorted(k for k, v in s.items() if v == COMPUTED)
    assert computed == sorted([("cal-4", "source"), ("cal-4", "mean"), ("_groups/poses", "gather"),
                               ("scene-a", "offset"), ("scene-b", "offset")])
    assert all(v == REUSED for k, v in s.items() if k not in computed)
    total = sum(mean_image(seed) for seed in (21, 22, 23, 24))
    out = xr.open_zarr(project / "work" / "scene-b" / "offset.zarr")["image"].values
    np.testing.assert_allclose(out, mean_image(12) - total, rtol=1e-4, atol=1e-5)


def test_a_failing_member_skips_the_group_node_naming_it(project, registry):
    (project / "catalog.yaml").write_text(CATALOG.replace("{seed: 22}", "{seed: 22, fail: true}"))
    s = {(r.capture, r.node): r for r in run_plan(compile_pipeline(project / "pipeline.yaml", registry),
                                                  progress=False)}
    assert s[("cal-2", "source")].status == FAILED
    gather = s[("_groups/poses", "gather")]
    assert gather.status == SKIPPED and gather.error == "upstream cal-2/mean skipped"
    assert s[("scene-a", "offset")].status == SKIPPED
    assert s[("scene-a", "mean")].status == COMPUTED and s[("cal-1", "mean")].status == COMPUTED
    assert not (project / "work" / "_groups" / "poses" / "gather.zarr").exists()


def test_validate_lists_groups_and_inspect_shows_the_members(project, capsys, toy_plugin):
    assert main(["validate", str(project / "pipeline.yaml")]) == 0
    out = capsys.readouterr().out
    assert "group poses (glob 'cal-*', kind 'poses', 3 members): cal-1, cal-2, cal-3; group nodes gather" in out
    assert "group scenes (metadata {'role': 'scene'}, 2 members): scene-a, scene-b" in out
    assert main(["run", str(project / "pipeline.yaml"), "--no-progress"]) == 0
    assert "_groups/poses" in capsys.readouterr().out  # the summary has a row for the group
    assert main(["inspect", str(project / "work" / "_groups" / "poses" / "gather.zarr")]) == 0
    out = capsys.readouterr().out
    assert '@lfgraph:members: ["cal-1", "cal-2", "cal-3"]' in out and "@lfgraph:group: poses" in out


def test_explicit_list_groups_and_a_command_line_selection(project, registry):
    text = PIPELINE.replace('{glob: "cal-*", kind: poses}', "{captures: [cal-3, cal-1], kind: poses}")
    (project / "pipeline.yaml").write_text(text)
    plan = compile_pipeline(project / "pipeline.yaml", registry)
    assert plan.groups.members["poses"] == ["cal-3", "cal-1"]  # the list's order
    plan = compile_pipeline(project / "pipeline.yaml", registry, captures=["cal-1", "cal-3", "scene-b"])
    assert plan.groups.members["scenes"] == ["scene-b"]


HEAD = "catalog: catalog.yaml\nworkdir: work\n"
GATHER = "  gather:\n    plugin: toy-gather\n    group: {group}\n    inputs: {{images: mean}}\n"
MEAN = "  mean:\n    plugin: toy-mean\n    inputs: {lf: source}\n"

CASES = {
    "unknown group": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: poses}\nstages:\n" + MEAN + GATHER.format(group="posse"),
        r"bad.yaml:11:5 stages.gather.group: unknown group 'posse'; did you mean 'poses'\? \(groups: poses\)"),
    "empty group": (
        HEAD + "groups:\n  poses: {glob: 'pose-*', kind: poses}\nstages:\n" + MEAN + GATHER.format(group="poses"),
        r"bad.yaml:4:3 groups.poses: group 'poses' is empty \(it matches no capture of the catalog\)"),
    "wrong kind": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: depth-sweep}\nstages:\n" + MEAN + GATHER.format(group="poses"),
        r"bad.yaml:11:5 stages.gather.group: stage 'toy-gather' runs over groups of kind 'poses'; "
        r"'poses' is a group of kind 'depth-sweep'"),
    "too few members": (
        HEAD + "groups:\n  poses: {captures: [cal-1], kind: poses}\nstages:\n" + MEAN + GATHER.format(group="poses"),
        r"bad.yaml:11:5 stages.gather.group: stage 'toy-gather' needs at least 2 captures; group 'poses' has 1"),
    "unknown member": (
        HEAD + "groups:\n  poses: {captures: [cal-1, cal-22], kind: poses}\nstages:\n" + MEAN + GATHER.format(group="poses"),
        r"bad.yaml:4:\d+ groups.poses.captures\[1\]: no capture 'cal-22' in the catalog; did you mean 'cal-2'\?"),
    "two selectors": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', captures: [cal-1]}\nstages:\n" + MEAN,
        r"bad.yaml:4:3 groups.poses: a group needs exactly one of captures, glob, metadata \(got captures, glob\)"),
    "cycle through a group": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: poses}\nstages:\n"
        "  mean:\n    plugin: toy-offset\n    inputs: {image: source, reference: gather}\n" + GATHER.format(group="poses"),
        r"bad.yaml:\d+:5 stages\.(mean|gather)\.inputs: cycle: .*gather \(over group poses\).*"),
    "group stage without a group": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: poses}\nstages:\n" + MEAN
        + "  gather:\n    plugin: toy-gather\n    inputs: {images: mean}\n",
        r"bad.yaml:9:3 stages.gather: stage 'toy-gather' runs once over a group of captures: add "
        r"`group: NAME` \(groups: poses\)"),
    "per-capture stage given a group": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: poses}\nstages:\n"
        "  mean:\n    plugin: toy-mean\n    group: poses\n    inputs: {lf: source}\n",
        r"bad.yaml:8:5 stages.mean.group: stage 'toy-mean' runs per capture, not over a group "
        r"\(to run it for a group's members only, use members_of\)"),
    "group input not run for every member": (
        HEAD + "groups:\n  poses: {glob: 'cal-*', kind: poses}\n  scenes: {metadata: role}\nstages:\n"
        "  mean:\n    plugin: toy-mean\n    members_of: scenes\n    inputs: {lf: source}\n" + GATHER.format(group="poses"),
        r"bad.yaml:\d+:\d+ stages.gather.inputs.images: 'mean' does not run for cal-1, cal-2, cal-3 of group 'poses'"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_group_config_errors_are_located(project, registry, case):
    text, pattern = CASES[case]
    (project / "bad.yaml").write_text(text)
    with pytest.raises(ConfigErrors) as exc:
        compile_pipeline(project / "bad.yaml", registry)
    messages = [str(e) for e in exc.value.errors]
    assert any(re.search("(^|/)" + pattern + "$", m) for m in messages), messages


def test_in_memory_members_and_group_nodes(project, registry):
    """`persist: false` on the per-capture node a group stage gathers, and on the group node
    itself: the group stage gets its members' outputs from memory, its dependents its own."""
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(PIPELINE.replace("    inputs: {lf: source}\n", "    inputs: {lf: source}\n    persist: false\n")
                        .replace("    inputs: {images: mean}\n", "    inputs: {images: mean}\n    persist: false\n"))
    results = run_plan(compile_pipeline(pipeline, registry), progress=False)
    assert set(statuses(results).values()) == {COMPUTED}
    assert not (project / "work" / "_groups" / "poses" / "gather.zarr").exists()
    assert not list((project / "work").glob("*/mean.zarr"))
    total = sum(mean_image(seed) for seed in (21, 22, 23))
    for name, seed in (("scene-a", 11), ("scene-b", 12)):
        out = xr.open_zarr(project / "work" / name / "offset.zarr")["image"].values
        np.testing.assert_allclose(out, mean_image(seed) - total, rtol=1e-4, atol=1e-5)
    again = statuses(run_plan(compile_pipeline(pipeline, registry), progress=False))
    assert set(again.values()) == {REUSED}
