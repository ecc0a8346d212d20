"""Every config problem is reported with file:line:col, the key path and a did-you-mean."""

import warnings

import pytest

from lfgraph.cli import main
from lfgraph.compile import compile_pipeline
from lfgraph.config.errors import ConfigErrors
from lfgraph.plugins import load_plugins


@pytest.fixture
def registry(toy_plugin):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_plugins().registry


def compile_text(proj, text, registry):
    path = proj / "bad.yaml"
    path.write_text(text)
    return compile_pipeline(path, registry)


HEAD = "catalog: catalog.yaml\nworkdir: work\nstages:\n"

CASES = {
    "unknown plugin": (
        HEAD + "  scaled:\n    plugin: toy-scael\n    inputs: {lf: source}\n",
        r"bad.yaml:5:5 stages.scaled.plugin: unknown plugin 'toy-scael'; did you mean 'toy-scale'\?"),
    "bad param type": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factor: lots}\n",
        r"bad.yaml:7:14 stages.scaled.params.factor: Input should be a valid number.*\(got 'lots'\)"),
    "unknown param": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factr: 2}\n",
        r"bad.yaml:7:14 stages.scaled.params.factr: unknown key 'factr'; did you mean 'factor'\?"),
    "cycle": (
        HEAD + "  a:\n    plugin: toy-scale\n    inputs: {lf: b}\n  b:\n    plugin: toy-scale\n    inputs: {lf: a}\n",
        r"bad.yaml:\d+:5 stages\.[ab]\.inputs: cycle: (a → b → a|b → a → b)"),
    "dangling input": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: sorce}\n",
        r"bad.yaml:6:14 stages.scaled.inputs.lf: unknown node 'sorce'; did you mean 'source'\?"),
    "unknown input name": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source, lff: source}\n",
        r"stages.scaled.inputs.lff: stage 'toy-scale' has no input 'lff'; did you mean 'lf'\?"),
    "missing input": (
        HEAD + "  scaled:\n    plugin: toy-scale\n",
        r"bad.yaml:4:3 stages.scaled: stage 'toy-scale' needs input 'lf'"),
    "per-source override of an unknown source": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    per_source: {cap-z: {factor: 2}}\n",
        r"bad.yaml:7:18 stages.scaled.per_source.cap-z: no source 'cap-z' in the catalog; did you mean 'cap-[a-d]'\?"),
    "per-source override with a bad param": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    per_source: {cap-a: {factr: 2}}\n",
        r"bad.yaml:7:26 stages.scaled.per_source.cap-a.factr: unknown key 'factr'; did you mean 'factor'\?"),
    "unknown top-level key": (
        "catalog: catalog.yaml\nworkdirr: w\nstages: {}\n",
        r"bad.yaml:2:1 workdirr: unknown key 'workdirr'; did you mean 'workdir'\?"),
    "unknown source": (
        "catalog: catalog.yaml\nsources: [cap-a, cap-x]\nstages: {}\n",
        r"bad.yaml:2:18 sources\[1\]: no source 'cap-x' in the catalog; did you mean 'cap-[a-d]'\?"),
    "bad yaml": (
        "catalog: catalog.yaml\nstages: {a: [1, 2}\n",
        r"bad.yaml:2:18 invalid YAML"),
    "python tag refused": (
        "catalog: !!python/object/apply:os.system ['echo hi']\nstages: {}\n",
        r"bad.yaml:1:10 catalog: unsupported YAML value"),
    "missing catalog": (
        "catalog: nowhere.yaml\nstages: {}\n",
        r"nowhere.yaml file not found"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_pipeline_is_reported_with_position(case, toy_project, registry):
    text, pattern = CASES[case]
    with pytest.raises(ConfigErrors, match=pattern):
        compile_text(toy_project, text, registry)


def test_all_errors_are_collected(toy_project, registry):
    text = HEAD + ("  a:\n    plugin: toy-scael\n    inputs: {lf: source}\n"
                   "  b:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factr: 2, factor: x}\n")
    with pytest.raises(ConfigErrors) as info:
        compile_text(toy_project, text, registry)
    messages = [str(e) for e in info.value.errors]
    assert len(messages) == 3, messages
    assert any("toy-scael" in m for m in messages)
    assert any("factr" in m for m in messages) and any("params.factor" in m for m in messages)


def test_bad_catalog_driver_points_into_the_catalog(toy_project, registry):
    (toy_project / "catalog.yaml").write_text("sources:\n  x:\n    driver: toy-rmap\n    args: {sed: 1}\n")
    with pytest.raises(ConfigErrors) as info:
        compile_text(toy_project, "catalog: catalog.yaml\nstages: {}\n", registry)
    text = str(info.value)
    assert "catalog.yaml:3:5 sources.x.driver: unknown driver 'toy-rmap'; did you mean 'toy-ramp'?" in text


def test_validate_command_exit_codes(toy_project, capsys):
    assert main(["validate", str(toy_project / "pipeline.yaml")]) == 0
    assert "4 capture(s)" in capsys.readouterr().out
    bad = toy_project / "bad.yaml"
    bad.write_text(HEAD + "  s:\n    plugin: nope\n    inputs: {lf: source}\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "stages.s.plugin: unknown plugin 'nope'" in err and "nothing was run" in err
