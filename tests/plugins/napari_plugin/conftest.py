"""A small workdir written by ``lfgraph run``: the layered synthetic scene (known α per object),
its focal stack and α search."""

from __future__ import annotations

import textwrap

import pytest

from lfgraph.cli import main
from napari_scene import ALPHA, SCENE_ARGS, SEARCH_ALPHA



@pytest.fixture(scope="session")
def scene_workdir(tmp_path_factory):
    root = tmp_path_factory.mktemp("napari-workdir")
    (root / "catalog.yaml").write_text(textwrap.dedent(f"""
        captures:
          scene:
            driver: synthetic-scene
            args: {SCENE_ARGS}
    """))
    (root / "pipeline.yaml").write_text(textwrap.dedent(f"""
        catalog: catalog.yaml
        workdir: work
        stages:
          stack:
            plugin: focal-stack
            inputs: {{lf: source}}
            params: {{alpha: {ALPHA}}}
          search:
            plugin: alpha-search
            inputs: {{lf: source}}
            params: {{alpha: {SEARCH_ALPHA}}}
    """))
    assert main(["run", str(root / "pipeline.yaml"), "--no-progress"]) == 0
    return root / "work"
