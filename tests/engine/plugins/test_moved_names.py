"""Names that moved out of the engine into the plugin whose convention they are keep a deprecated
alias for one release; the engine's shared model keeps only shared names."""

import importlib

import pytest

from lfgraph.testing import SHARED_DATA_ENV, shared_data

MOVED = [("lfgraph.model", "alpha_from_lftoolbox_shiftsum_slope", "lfgraph_plugins.baselines.alpha"),
         ("lfgraph.model", "lftoolbox_shiftsum_slope_from_alpha", "lfgraph_plugins.baselines.alpha"),
         ("lfgraph.model", "VIEW_FILE_STEM", "lfgraph_plugins.export.names"),
         ("lfgraph.model", "view_file_stem", "lfgraph_plugins.export.names"),
         ("lfgraph.params", "PAPER_ALPHA", "lfgraph_plugins.refocus.grid"),
         ("lfgraph.errors", "MAX_VIEWS_PER_AXIS", "lfgraph_plugins.readers.bounds"),
         ("lfgraph.errors", "MAX_VIEWS", "lfgraph_plugins.readers.bounds"),
         ("lfgraph.errors", "MAX_IMAGE_SIDE", "lfgraph_plugins.lytro.bounds"),
         ("lfgraph.errors", "MAX_CONTAINER_BYTES", "lfgraph_plugins.lytro.bounds")]


@pytest.mark.parametrize(("old", "name", "new"), MOVED, ids=[f"{o}.{n}" for o, n, _ in MOVED])
def test_the_old_name_warns_and_is_the_new_one(old, name, new):
    with pytest.warns(DeprecationWarning, match=rf"{old}\.{name} moved to {new}\.{name}; the old name goes"):
        alias = getattr(importlib.import_module(old), name)
    assert alias is getattr(importlib.import_module(new), name)
    assert name not in vars(importlib.import_module(old))  # not defined twice


@pytest.mark.parametrize(("old", "new"), [("STACK_VAR", "FOCAL_STACK_VAR"), ("STACK_DIMS", "FOCAL_STACK_DIMS")])
def test_the_focal_stacks_old_constant_names_warn(old, new):
    import lfgraph.model

    with pytest.warns(DeprecationWarning, match=rf"lfgraph.model.{old} is now lfgraph.model.{new}"):
        assert getattr(lfgraph.model, old) == getattr(lfgraph.model, new)


def test_an_unknown_name_is_still_an_attribute_error():
    import lfgraph.model

    with pytest.raises(AttributeError, match="module 'lfgraph.model' has no attribute 'LF_VARS'"):
        lfgraph.model.LF_VARS  # noqa: B018


def test_shared_data_without_its_folder_named_skips_saying_so(monkeypatch):
    monkeypatch.delenv(SHARED_DATA_ENV)
    monkeypatch.delenv("LFGRAPH_REQUIRE_SHARED_DATA", raising=False)
    with pytest.raises(pytest.skip.Exception, match=rf"shared data not found: hci4d_antinous \({SHARED_DATA_ENV} is "
                                                     "not set"):
        shared_data("hci4d_antinous")
