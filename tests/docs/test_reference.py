"""The generated stage / reader reference covers every registered id and its parameters."""

import importlib.util
from pathlib import Path

HOOK = Path(__file__).resolve().parents[2] / "docs" / "hooks" / "reference.py"


def hook():
    spec = importlib.util.spec_from_file_location("lfgraph_docs_reference", HOOK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_registered_stage_and_reader_has_a_section_with_its_parameters():
    ref = hook()
    plugins = ref.load()
    pages = ref.reference_pages(plugins)
    assert ref.problems(plugins, pages) == []
    for kind, table, page in (("stage", plugins.registry.stages, "stages"),
                              ("reader", plugins.registry.readers, "readers")):
        text = pages[f"reference/{page}.md"]
        assert len(table) > 5, f"too few {kind}s registered: {sorted(table)}"
        for sid, cls in table.items():
            section = text.split(f"## `{sid}`", 1)[1].split("\n## ", 1)[0]
            for field in getattr(getattr(cls, "Params", None), "model_fields", {}):
                assert f"| `{field}` |" in section, f"{kind} {sid}: parameter {field} missing"


def test_a_plugin_that_failed_to_load_is_a_problem_naming_it():
    ref = hook()
    plugins = ref.load()
    plugins.infos.append(ref.loading_module().PluginInfo("mycam", "mycam_plugin", "mycam", "1.0", "failed", "ImportError: libfoo"))
    found = ref.problems(plugins, ref.reference_pages(plugins))
    assert any("'mycam'" in p and "libfoo" in p for p in found), found


def test_a_registered_id_missing_from_the_pages_is_a_problem():
    ref = hook()
    plugins = ref.load()
    pages = ref.reference_pages(plugins)
    pages["reference/stages.md"] = pages["reference/stages.md"].replace("## `focal-stack`", "## focal")
    assert any("'focal-stack'" in p for p in ref.problems(plugins, pages))


def test_the_command_line_page_has_every_command_a_plugin_contributes_too():
    text = hook().cli_page()
    for command in ("run", "validate", "plugins", "catalog", "inspect", "decode"):
        assert f"## `lfgraph {command}`" in text and f"usage: lfgraph {command}" in text, command
