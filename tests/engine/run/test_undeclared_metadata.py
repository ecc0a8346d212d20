"""A stage that looks up a capture metadata key it does not declare in ``metadata_keys`` fails its
node naming the stage and the key; nothing of that node is stored or marked complete.

The stages are a third-party plugin installed for the test (toy stages over the toy reader);
the truth is the catalog the test writes.
"""

from __future__ import annotations

import json
import pickle
import textwrap

import pytest

from lfgraph.cli import main
from lfgraph.plugins.metadata import DeclaredMetadata, UndeclaredMetadataError
from lfgraph.store.stores import is_complete

PEEK_PLUGIN = textwrap.dedent('''
    import numpy as np
    import xarray as xr

    from lfgraph import Params, Stage, hookimpl


    class PeekParams(Params):
        key: str = "rois"
        swallow: bool = False   # catch whatever the lookup raises and take a default
        member: bool = False    # a group stage: look in the first member's metadata


    class Peek(Stage):
        id = "toy-peek"
        description = "the length of the JSON of one metadata value"
        Params = PeekParams
        inputs = ("lf",)
        metadata_keys = ("rois", "label")

        def run(self, inputs, params, ctx):
            if params.swallow:
                try:
                    value = ctx.metadata.get(params.key, "default")
                except Exception:
                    value = "default"
            else:
                value = ctx.metadata.get(params.key, "default")
            return xr.Dataset({"n": ((), len(repr(value)))}, attrs={"value": repr(value)})


    class GroupPeek(Stage):
        id = "toy-group-peek"
        description = "one member's metadata value"
        Params = PeekParams
        inputs = ("lf",)
        metadata_keys = ("label",)
        group_stage = True

        def run(self, inputs, params, ctx):
            first = ctx.members[0]
            value = (ctx.member_metadata.get(first) or {}).get(params.key)
            return xr.Dataset({"n": ((), len(repr(value)))}, attrs={"value": repr(value)})


    @hookimpl
    def lfgraph_register_stages(register):
        register(Peek)
        register(GroupPeek)
''')

CATALOG = """\
sources:
  cap-a: {driver: toy-ramp, args: {seed: 1}, metadata: {label: first, colour: red, rois: {r: [0, 4, 0, 4]}}}
  cap-b: {driver: toy-ramp, args: {seed: 2}, metadata: {colour: blue}}
"""


def pipeline(params: str, *, group: bool = False) -> str:
    stage = ("  peek: {plugin: toy-group-peek, group: all, inputs: {lf: source}, params: " + params + "}\n"
             if group else "  peek: {plugin: toy-peek, inputs: {lf: source}, params: " + params + "}\n"
             "  after: {plugin: toy-peek, inputs: {lf: peek}, params: {key: label}}\n")
    return ("catalog: catalog.yaml\nworkdir: work\nsources: [cap-a, cap-b]\n"
            + ("groups:\n  all: {sources: [cap-a, cap-b]}\n" if group else "") + "stages:\n" + stage)


@pytest.fixture
def project(tmp_path, install_plugin, monkeypatch):
    install_plugin("peekplug", {"peekplug": "peekplug"}, {"peekplug": PEEK_PLUGIN})
    (tmp_path / "catalog.yaml").write_text(CATALOG)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run(project, capsys, params: str, *, group: bool = False) -> tuple[int, dict, str]:
    (project / "pipeline.yaml").write_text(pipeline(params, group=group))
    code = main(["run", "pipeline.yaml", "--no-progress", "--json"])
    out = capsys.readouterr()
    return code, json.loads(out.out), out.err


def test_an_undeclared_key_fails_the_node_naming_stage_and_key(project, capsys):
    code, summary, _ = run(project, capsys, "{key: colour}")
    assert code == 1
    message = ("UndeclaredMetadataError: stage 'toy-peek' read metadata key 'colour' that it does not declare "
               "in metadata_keys (declared: 'rois', 'label')")
    for capture in ("cap-a", "cap-b"):  # set in the catalog for both: still refused
        nodes = summary["captures"][capture]["nodes"]
        assert nodes["peek"]["status"] == "failed" and nodes["peek"]["error"] == message
        assert nodes["after"]["status"] == "skipped"
        assert nodes["source"]["status"] == "computed"
        assert not (project / "work" / capture / "peek.zarr").exists()
        assert not (project / "work" / capture / "after.zarr").exists()
        assert is_complete(project / "work" / capture / "source.zarr")
    rows = (project / "work" / "results.csv").read_text()
    assert f"peek failed: {message}" in rows


def test_a_stage_that_catches_the_error_still_fails(project, capsys):
    code, summary, _ = run(project, capsys, "{key: colour, swallow: true}")
    assert code == 1
    error = summary["captures"]["cap-a"]["nodes"]["peek"]["error"]
    assert error.startswith("UndeclaredMetadataError: stage 'toy-peek' read metadata key 'colour'")
    assert not (project / "work" / "cap-a" / "peek.zarr").exists()


def test_declared_keys_read_as_the_catalog_sets_them_absent_ones_as_absent(project, capsys):
    import xarray as xr

    code, _, _ = run(project, capsys, "{key: label}")
    assert code == 0
    values = {c: xr.open_zarr(project / "work" / c / "peek.zarr").attrs["value"] for c in ("cap-a", "cap-b")}
    assert values == {"cap-a": "'first'", "cap-b": "'default'"}  # cap-b sets no label: the stage's default


def test_a_group_stage_reading_an_undeclared_member_key_fails_naming_the_member(project, capsys):
    code, summary, _ = run(project, capsys, "{key: colour}", group=True)
    assert code == 1
    node = summary["captures"]["_groups/all"]["nodes"]["peek"]
    assert node["status"] == "failed"
    assert node["error"] == ("UndeclaredMetadataError: stage 'toy-group-peek' read metadata key 'colour' that it does "
                             "not declare in metadata_keys (declared: 'label'; metadata of member 'cap-a')")
    assert not (project / "work" / "_groups" / "all" / "peek.zarr").exists()
    code, _, _ = run(project, capsys, "{key: label}", group=True)
    assert code == 0


def test_the_checked_view_survives_pickling_and_the_idioms_that_would_bypass_it():
    md = DeclaredMetadata({"rois": {"a": [0, 1, 0, 1]}}, stage="s", declared=("rois", "label"))
    for view in (md, pickle.loads(pickle.dumps(md)), md.copy(), DeclaredMetadata({}, stage="s", declared=()) or {}):
        with pytest.raises(UndeclaredMetadataError, match="stage 's' read metadata key 'colour'"):
            view.get("colour")
        with pytest.raises(UndeclaredMetadataError):
            "colour" in view  # noqa: B015
        with pytest.raises(UndeclaredMetadataError):
            view["colour"]
    assert md["rois"] == {"a": [0, 1, 0, 1]} and md.get("label", 7) == 7 and "label" not in md
    with pytest.raises(KeyError):
        md["label"]  # declared, not set: a plain KeyError
    assert pickle.loads(pickle.dumps(md)).declared == ("rois", "label")
