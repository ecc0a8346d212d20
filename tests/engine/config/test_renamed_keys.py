"""A catalog entry is a *capture*: the old name *source* in config and on the command line is still
read for one release, with one warning pointing at it (``file:line:col key: …``), and plans the
same nodes with the same fingerprints as the new name (stores of older workdirs are reused)."""

import warnings

import pytest

from lfgraph.cli import main
from lfgraph.config.aliases import ConfigDeprecationWarning
from lfgraph.config.errors import ConfigErrors
from lfgraph.plan.compile import compile_pipeline

NEW_CATALOG = "captures:\n  cap-a: {driver: toy-ramp, args: {seed: 1}}\n  cap-b: {driver: toy-ramp, args: {seed: 2}}\n"
NEW_PIPELINE = """\
catalog: catalog.yaml
captures: [cap-b, cap-a]
groups:
  both: {captures: [cap-a, cap-b]}
workdir: work
stages:
  scaled:
    plugin: toy-scale
    inputs: {lf: source}
    per_capture: {cap-b: {factor: 5.0}}
"""
#: Where the old keys stand in OLD_PIPELINE / OLD_CATALOG (line, column), counted by hand.
OLD_KEYS = {("pipeline.yaml", "sources"): (2, 1), ("pipeline.yaml", "groups.both.sources"): (4, 10),
            ("pipeline.yaml", "stages.scaled.per_source"): (10, 5), ("catalog.yaml", "sources"): (1, 1)}
OLD_PIPELINE = (NEW_PIPELINE.replace("captures: [cap-b", "sources: [cap-b").replace("{captures:", "{sources:")
                .replace("per_capture:", "per_source:"))
OLD_CATALOG = NEW_CATALOG.replace("captures:", "sources:")


def _project(folder, pipeline, catalog):
    folder.mkdir()
    (folder / "pipeline.yaml").write_text(pipeline)
    (folder / "catalog.yaml").write_text(catalog)
    return folder / "pipeline.yaml"


def _plan_and_warnings(path, registry, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = compile_pipeline(path, registry, **kw)
    return plan, [str(w.message) for w in caught if issubclass(w.category, ConfigDeprecationWarning)]


def test_the_old_keys_plan_what_the_new_ones_do_and_each_warns_once_where_it_stands(tmp_path, registry):
    new, said = _plan_and_warnings(_project(tmp_path / "new", NEW_PIPELINE, NEW_CATALOG), registry)
    assert said == []
    old, said = _plan_and_warnings(_project(tmp_path / "old", OLD_PIPELINE, OLD_CATALOG), registry)
    assert len(said) == len(OLD_KEYS)
    for (file, key), (line, col) in OLD_KEYS.items():
        assert sum(f"{file}:{line}:{col} {key}: " in m for m in said) == 1, (key, said)
    assert all("is read until the next release" in m for m in said)
    assert old.captures == new.captures == ["cap-b", "cap-a"]  # the selection's order
    assert old.groups.members == new.groups.members == {"both": ["cap-a", "cap-b"]}
    assert old.tasks[("cap-b", "scaled")].params.factor == 5.0  # per_source still overrides
    assert {k: t.fingerprint for k, t in old.tasks.items()} == {k: t.fingerprint for k, t in new.tasks.items()}


def test_both_names_in_one_mapping_is_an_error_at_the_old_key(tmp_path, registry):
    path = _project(tmp_path / "p", NEW_PIPELINE.replace("captures: [cap-b, cap-a]\n",
                                                         "captures: [cap-b, cap-a]\nsources: [cap-a]\n"), NEW_CATALOG)
    with pytest.raises(ConfigErrors) as info, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        compile_pipeline(path, registry)
    assert "pipeline.yaml:3:1 sources: 'sources' is the old name of 'captures': give only 'captures'" in str(info.value)


def test_compile_pipeline_reads_the_old_keyword(tmp_path, registry):
    path = _project(tmp_path / "p", NEW_PIPELINE, NEW_CATALOG)
    with pytest.warns(ConfigDeprecationWarning, match=r"compile_pipeline\(sources=\.\.\.\) is the old name of captures="):
        plan = compile_pipeline(path, registry, sources=["cap-a"])
    assert plan.captures == ["cap-a"]


def test_the_command_line_prints_each_old_key_once_and_reads_the_old_flag(tmp_path, toy_only, capsys):
    path = _project(tmp_path / "old", OLD_PIPELINE, OLD_CATALOG)
    assert main(["run", str(path), "--no-progress", "--sources", "cap-a"]) == 0
    out = capsys.readouterr()
    assert "--sources is the old name of --captures" in out.err
    for (file, key), (line, col) in OLD_KEYS.items():
        said = [t for t in out.err.splitlines() if t.startswith("warning: ") and f"/{file}:{line}:{col} {key}: " in t]
        assert len(said) == 1, out.err
    assert "2 computed, 0 reused" in out.out  # cap-a only: its source and scaled
    (tmp_path / "old" / "pipeline.yaml").write_text(NEW_PIPELINE)
    (tmp_path / "old" / "catalog.yaml").write_text(NEW_CATALOG)
    assert main(["run", str(path), "--no-progress", "--captures", "cap-a"]) == 0
    out = capsys.readouterr()
    assert "warning:" not in out.err
    assert "0 computed, 2 reused" in out.out, "the renamed config reuses what the old one stored"
    assert main(["run", str(path), "--captures", "cap-a", "--sources", "cap-b"]) == 2
    assert "error: --sources is the old name of --captures: give only --captures" in capsys.readouterr().err
