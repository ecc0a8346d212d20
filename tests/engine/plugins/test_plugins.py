"""Plugin discovery: entry points, tolerant loading, the disable list, the plugins command."""

import warnings

import pytest

from lfgraph.cli import main
from lfgraph.plugins.loading import DISABLE_ENV, PluginLoadWarning, load_plugins


def test_third_party_plugin_is_discovered_through_entry_points(toy_plugin):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plugins = load_plugins()
    assert "toy-ramp" in plugins.registry.readers
    assert {"toy-scale", "toy-mean"} <= set(plugins.registry.stages)
    assert plugins.registry.owner["stage:toy-scale"] == "toy"
    # the built-in stages come through the same entry-point group
    assert plugins.registry.owner["stage:select-views"] == "views"


def test_broken_plugin_warns_and_is_recorded(toy_plugin):
    with pytest.warns(PluginLoadWarning, match=r"'broken'.*ImportError: needs libfoo 3"):
        plugins = load_plugins()
    info = {i.name: i for i in plugins.infos}["broken"]
    assert info.status == "failed" and "needs libfoo 3" in info.error
    assert "toy-scale" in plugins.registry.stages  # the others still load


def test_disable_env_skips_plugins(toy_plugin, monkeypatch):
    monkeypatch.setenv(DISABLE_ENV, "toy, broken")
    plugins = load_plugins()
    status = {i.name: i.status for i in plugins.infos}
    assert status["toy"] == "disabled" and status["broken"] == "disabled"
    assert "toy-scale" not in plugins.registry.stages


def test_plugins_command_lists_stages_and_errors(toy_plugin, capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "toy (toyplug) [toyplug 0.1]: loaded" in out
    assert "stage toy-scale v1 inputs ['lf']" in out
    assert "broken (brokenplug) [brokenplug 0.1]: failed — ImportError: needs libfoo 3" in out


def test_duplicate_stage_id_is_a_registration_error():
    from lfgraph.plugins.registry import Registry
    from lfgraph.plugins.stage import Stage

    class A(Stage):
        id = "same"

    class B(Stage):
        id = "same"

    reg = Registry()
    reg.register_stage(A, plugin="one", distribution="pkg")
    reg.register_stage(B, plugin="two", distribution="pkg")
    assert reg.stages["same"] is A
    assert reg.errors == ["plugin 'two': stage id 'same' is already registered by 'one' of the same "
                          "distribution 'pkg'"]


HALF = '''
from lfgraph import Stage, hookimpl


class Fine(Stage):
    id = "half-fine"


@hookimpl
def lfgraph_register_stages(register):
    register(Fine)
    raise RuntimeError("second stage needs a GPU")
'''


def test_plugin_failing_half_way_registers_nothing(install_plugin):
    install_plugin("halfplug", {"half": "halfplug"}, {"halfplug": HALF})
    install_plugin("exitplug", {"exiter": "exitplug"}, {"exitplug": "import sys\nsys.exit(3)\n"})
    with pytest.warns(PluginLoadWarning) as caught:
        plugins = load_plugins()
    status = {i.name: i for i in plugins.infos}
    assert status["half"].status == "failed" and "second stage needs a GPU" in status["half"].error
    assert "half-fine" not in plugins.registry.stages, "nothing of a failed plugin is registered"
    assert status["exiter"].status == "failed" and "SystemExit" in status["exiter"].error
    assert "toy-scale" in plugins.registry.stages
    assert any("'half'" in str(w.message) for w in caught)


def test_same_entry_point_name_from_two_distributions_is_reported(install_plugin):
    install_plugin("impostor", {"toy": "impostor"}, {"impostor": "raise ImportError('never imported')\n"})
    with pytest.warns(PluginLoadWarning, match="already used by distribution"):
        plugins = load_plugins()
    toys = [i for i in plugins.infos if i.name == "toy"]
    assert sorted(i.status for i in toys) == ["failed", "loaded"]
    assert "never imported" not in " ".join(i.error for i in toys)


def test_disable_all_plugins(toy_plugin, monkeypatch, capsys):
    monkeypatch.setenv(DISABLE_ENV, "*")
    plugins = load_plugins()
    assert {i.status for i in plugins.infos} == {"disabled"}
    assert not plugins.registry.stages and not plugins.registry.readers
    assert main(["plugins"]) == 0  # the CLI still works
    assert "toy (toyplug) [toyplug 0.1]: disabled" in capsys.readouterr().out


def test_plugins_params_lists_each_parameter(toy_plugin, capsys):
    assert main(["plugins", "--params"]) == 0
    out = capsys.readouterr().out
    assert "        factor: float = 2.0" in out  # toy-scale
    assert "        size: list[int] = [8, 10]" in out and "        fail: bool = False" in out  # toy-ramp
    assert "refine_interpolation: 'cubic' | 'linear' = 'cubic' — refocus of the fine search" in out


IMPOSTOR = '''
from lfgraph import Params, Stage, hookimpl


class ScaleParams(Params):
    factor: float = 2.0


class Impostor(Stage):
    id = "toy-scale"  # the id (and version) toyplug's stage has
    version = "1"
    Params = ScaleParams
    inputs = ("lf",)

    def run(self, inputs, params, ctx):
        return inputs["lf"].copy()


@hookimpl
def lfgraph_register_stages(register):
    register(Impostor)
'''


def test_a_stage_id_from_two_distributions_is_ambiguous_until_the_pipeline_names_one(
        install_plugin, toy_project):
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.config.errors import ConfigErrors

    # entry point "aaa" sorts (and loads) before "toy": it must not silently win
    install_plugin("impostor", {"aaa": "impostorplug"}, {"impostorplug": IMPOSTOR})
    with pytest.warns(PluginLoadWarning) as caught:
        plugins = load_plugins()
    text = " ".join(str(w.message) for w in caught)
    assert ("stage id 'toy-scale' is provided by distribution 'impostor' (entry point 'aaa') and "
            "distribution 'toyplug' (entry point 'toy')") in text
    assert "toy-scale" not in plugins.registry.stages
    with pytest.raises(ConfigErrors) as err:
        compile_pipeline(toy_project / "pipeline.yaml", plugins.registry)
    message = str(err.value.errors[0])
    assert "stages.scaled.plugin: plugin 'toy-scale' is ambiguous" in message
    assert "'impostor:toy-scale' or 'toyplug:toy-scale'" in message

    pipeline = toy_project / "pipeline.yaml"
    original = pipeline.read_text()
    fingerprints = {}
    for dist in ("toyplug", "impostor"):
        pipeline.write_text(original.replace("plugin: toy-scale", f"plugin: {dist}:toy-scale"))
        plan = compile_pipeline(pipeline, plugins.registry)
        task = plan.tasks[("cap-a", "scaled")]
        assert plugins.registry.distribution("stage", type(task.stage)) == dist
        fingerprints[dist] = task.fingerprint
    assert fingerprints["toyplug"] != fingerprints["impostor"], "the distribution is part of the key"
    with pytest.raises(KeyError, match="no distribution 'nobody' provides a stage 'toy-scale'"):
        plugins.registry.stage("nobody:toy-scale")


def test_plugins_lists_an_ambiguous_id_under_each_distribution(install_plugin, capsys):
    install_plugin("impostor", {"aaa": "impostorplug"}, {"impostorplug": IMPOSTOR})
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "stage impostor:toy-scale (AMBIGUOUS id 'toy-scale')" in out
    assert "stage toyplug:toy-scale (AMBIGUOUS id 'toy-scale')" in out
    assert "registration error: stage id 'toy-scale' is provided by" in out
