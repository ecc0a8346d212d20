"""Every hook is called through pluggy: a hook function's signature is checked against its spec,
and an unmarked ``lfgraph_*`` function is still taken as a hook (as it always was)."""

import warnings

import pytest

from lfgraph.plugins.loading import PluginLoadWarning, load_plugins

UNMARKED = '''
from lfgraph import Stage


class Plain(Stage):
    id = "plain-unmarked"


def lfgraph_register_stages(register):
    register(Plain)
'''

MISSPELT = '''
from lfgraph import Stage, hookimpl


class Odd(Stage):
    id = "odd-one"


@hookimpl
def lfgraph_register_stages(registr):
    registr(Odd)
'''


def test_an_unmarked_hook_function_still_registers(install_plugin):
    install_plugin("plainplug", {"plain": "plainplug"}, {"plainplug": UNMARKED})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plugins = load_plugins()
    assert plugins.registry.owner["stage:plain-unmarked"] == "plain"
    assert plugins.manager.has_plugin("plain")


def test_a_hook_whose_arguments_are_not_the_specs_fails_that_plugin_alone(install_plugin):
    install_plugin("oddplug", {"odd": "oddplug"}, {"oddplug": MISSPELT})
    with pytest.warns(PluginLoadWarning, match=r"(?s)'odd'.*failed to load: PluginValidationError: "
                                               r".*\{'registr'\} are declared in the hookimpl"):
        plugins = load_plugins()
    assert "odd-one" not in plugins.registry.stages
    assert {i.name: i.status for i in plugins.infos}["odd"] == "failed"
    assert "toy-scale" in plugins.registry.stages  # the others load
