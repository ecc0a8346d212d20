"""Every config problem is reported with file:line:col, the key path and a did-you-mean."""


import pytest

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.config.errors import ConfigErrors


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
    "per-capture override of an unknown capture": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    per_capture: {cap-z: {factor: 2}}\n",
        r"bad.yaml:7:19 stages.scaled.per_capture.cap-z: no capture 'cap-z' in the catalog; did you mean 'cap-[a-d]'\?"),
    "per-capture override with a bad param": (
        HEAD + "  scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    per_capture: {cap-a: {factr: 2}}\n",
        r"bad.yaml:7:27 stages.scaled.per_capture.cap-a.factr: unknown key 'factr'; did you mean 'factor'\?"),
    "unknown top-level key": (
        "catalog: catalog.yaml\nworkdirr: w\nstages: {}\n",
        r"bad.yaml:2:1 workdirr: unknown key 'workdirr'; did you mean 'workdir'\?"),
    "unknown capture": (
        "catalog: catalog.yaml\ncaptures: [cap-a, cap-x]\nstages: {}\n",
        r"bad.yaml:2:19 captures\[1\]: no capture 'cap-x' in the catalog; did you mean 'cap-[a-d]'\?"),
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
    (toy_project / "catalog.yaml").write_text("captures:\n  x:\n    driver: toy-rmap\n    args: {sed: 1}\n")
    with pytest.raises(ConfigErrors) as info:
        compile_text(toy_project, "catalog: catalog.yaml\nstages: {}\n", registry)
    text = str(info.value)
    assert "catalog.yaml:3:5 captures.x.driver: unknown driver 'toy-rmap'; did you mean 'toy-ramp'?" in text


def test_validate_command_exit_codes(toy_project, capsys):
    assert main(["validate", str(toy_project / "pipeline.yaml")]) == 0
    assert "4 capture(s)" in capsys.readouterr().out
    bad = toy_project / "bad.yaml"
    bad.write_text(HEAD + "  s:\n    plugin: nope\n    inputs: {lf: source}\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "stages.s.plugin: unknown plugin 'nope'" in err and "nothing was run" in err


MORE_CASES = {
    "key paths keep capitalised names": (
        HEAD + "  Scaled:\n    plugin: toy-scale\n    inputs: {lf: source}\n    per_capture:\n"
               "      cap-a: {factor: x}\n",
        r"bad.yaml:8:15 stages.Scaled.per_capture.cap-a.factor: Input should be a valid number"),
    "nested unknown key gets a did-you-mean": (
        HEAD + "  s:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factro: 2}\n",
        r"unknown key 'factro'; did you mean 'factor'\?"),
    "node name that is a path": (
        HEAD + "  ../escape:\n    plugin: toy-scale\n    inputs: {lf: source}\n",
        r"bad.yaml:4:3 stages.../escape: name '../escape' contains a path separator"),
    "hidden node name": (
        HEAD + "  .hidden:\n    plugin: toy-scale\n    inputs: {lf: source}\n",
        r"must not start with '.'"),
    "capture listed twice": (
        "catalog: catalog.yaml\ncaptures: [cap-a, cap-a]\nstages: {}\n",
        r"bad.yaml:2:19 captures\[1\]: capture 'cap-a' is listed twice"),
    "recursive alias": (
        "catalog: catalog.yaml\nstages: &s {a: *s}\n",
        r"bad.yaml:\d+:\d+ recursive YAML alias"),
    "alias bomb": (
        "catalog: catalog.yaml\n" + "".join(
            f"b{i}: &b{i} [" + ", ".join([f"*b{i - 1}" if i else "x"] * 10) + "]\n" for i in range(7))
        + "stages: {}\n",
        r"expands to more than \d+ values through aliases"),
    "deep nesting": (
        "catalog: catalog.yaml\nstages: " + "[" * 1200 + "]" * 1200 + "\n",
        r"bad.yaml invalid YAML: nested too deeply"),
}


@pytest.mark.parametrize("case", sorted(MORE_CASES))
def test_more_bad_pipelines_are_reported_with_position(case, toy_project, registry):
    text, pattern = MORE_CASES[case]
    with pytest.raises(ConfigErrors, match=pattern):
        compile_text(toy_project, text, registry)


def test_union_params_report_only_the_branch_that_applies(registry, tmp_path):
    from lfgraph.config.models import validate_model
    from lfgraph.config.yamlpos import load_yaml
    from lfgraph.params import AlphaSpec
    from lfgraph.plugins.stage import Params

    class P(Params):
        alpha: AlphaSpec = [0.0]

    def errors_for(text):
        f = tmp_path / "p.yaml"
        f.write_text(text)
        doc, errors = load_yaml(f, display="p.yaml"), []
        assert validate_model(P, doc.data, doc, (), errors) is None
        return [str(e) for e in errors]

    assert errors_for("alpha: [0, a]\n") == [
        "p.yaml:1:12 alpha[1]: Input should be a valid number, unable to parse string as a number (got 'a')"]
    assert errors_for("alpha: {start: 0, stop: 1, stpe: 0.1}\n") == [
        "p.yaml:1:1 alpha.step: required key is missing",
        "p.yaml:1:28 alpha.stpe: unknown key 'stpe'; did you mean 'step'? (known: start, step, stop)"]
    (one,) = errors_for("alpha: 3\n")
    assert one.startswith("p.yaml:1:1 alpha: Input should be a valid dictionary or instance of AlphaRange "
                          "or a valid list")


def test_yaml_merge_keys_and_null_sections(toy_project, registry):
    plan = compile_text(toy_project, HEAD + (
        "  base: &base\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factor: 2}\n"
        "  other:\n    <<: *base\n    params: {factor: 5}\n"
        "  plain:\n    plugin: toy-mean\n    inputs: {lf: source}\n    params:\n"), registry)
    assert plan.tasks[("cap-a", "base")].params.factor == 2
    assert plan.tasks[("cap-a", "other")].params.factor == 5
    assert plan.tasks[("cap-a", "other")].stage.id == "toy-scale"


CATALOG_CASES = {
    "bad yaml": ("captures:\n  x: {driver: toy-ramp\n", r"catalog.yaml:3:1 invalid YAML"),
    "unknown driver": ("captures:\n  x:\n    driver: toy-rmap\n",
                       r"catalog.yaml:3:5 captures.x.driver: unknown driver 'toy-rmap'; did you mean 'toy-ramp'\?"),
    "bad args": ("captures:\n  x:\n    driver: toy-ramp\n    args: {seed: many, Views: 3}\n",
                 r"catalog.yaml:4:12 captures.x.args.seed: Input should be a valid integer.*\n"
                 r".*catalog.yaml:4:24 captures.x.args.Views: unknown key 'Views'; did you mean 'views'\?"),
    "unknown capture key": ("captures:\n  x:\n    driver: toy-ramp\n    argz: {}\n",
                           r"catalog.yaml:4:5 captures.x.argz: unknown key 'argz'; did you mean 'args'\?"),
    "capture name that is a path": ("captures:\n  a/b:\n    driver: toy-ramp\n",
                                   r"catalog.yaml:2:3 captures.a/b: name 'a/b' contains a path separator"),
}


@pytest.mark.parametrize("case", sorted(CATALOG_CASES))
def test_catalog_errors_are_located_in_the_catalog(case, toy_project, registry, capsys):
    text, pattern = CATALOG_CASES[case]
    (toy_project / "catalog.yaml").write_text(text)
    with pytest.raises(ConfigErrors, match=pattern):
        compile_text(toy_project, "catalog: catalog.yaml\nstages: {}\n", registry)
    # `lfgraph catalog` on the broken catalog: exit 2, the same located errors, nothing listed
    assert main(["catalog", str(toy_project / "catalog.yaml")]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    import re

    assert re.search(pattern, out.err), out.err
    lines = [line for line in out.err.splitlines() if not line.startswith("warning: ")]
    assert lines[-1].endswith("error(s); nothing was run.")
    assert lines[:-1] and all(line.startswith("error: ") for line in lines[:-1]), out.err


def test_captures_on_the_command_line_are_reported_as_such(toy_project, capsys):
    code = main(["run", str(toy_project / "pipeline.yaml"), "--captures", "cap-a,cap-zz"])
    assert code == 2
    err = capsys.readouterr().err
    assert "error: command line --captures: no capture 'cap-zz' in the catalog; did you mean" in err
    assert "pipeline.yaml:" not in err
    assert not (toy_project / "work").exists(), "nothing was run"
    assert main(["run", str(toy_project / "pipeline.yaml"), "--no-progress", "--captures", "cap-a,cap-a,"]) == 0
    assert "3 computed, 0 reused" in capsys.readouterr().out, "a repeated capture runs once"


def test_validate_warns_about_captures_that_will_fail(toy_project, capsys, monkeypatch):
    from lfgraph.plugins.stage import Reader

    def boom(self, params, ctx):
        raise FileNotFoundError(f"{ctx.capture}: raw.png not found")

    monkeypatch.setattr(Reader, "source_files", boom)
    assert main(["validate", str(toy_project / "pipeline.yaml")]) == 0
    err = capsys.readouterr().err
    assert "warning: cap-a/source will fail: FileNotFoundError: cap-a: raw.png not found" in err
