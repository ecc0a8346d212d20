"""A workdir given as a URL (``scheme://…``) is a URL, never a local folder named after its scheme.

The truth: the text the user typed. ``file://`` names a local folder; object storage is a
location (see tests/engine/store/); a scheme fsspec has no backend for is refused naming the URL,
with exit 2 and nothing written — above all no ``nosuch:`` folder in the current directory (what
``pathlib.Path`` makes of the URL).
"""

from __future__ import annotations

import pytest

from lfgraph.cli import main
from lfgraph.store.location import UnsupportedWorkdir, resolve_workdir, url_scheme


@pytest.mark.parametrize("text, scheme", [("s3://bucket/demo", "s3"), ("GS://b", "gs"), ("az://c/p", "az"),
                                          ("memory://x", "memory"), ("file:///tmp/w", "file"),
                                          ("work/demo", None), ("s3:/bucket", None), ("C:\\work", None)])
def test_url_scheme(text, scheme):
    assert url_scheme(text) == scheme


def test_file_urls_name_the_local_folder(tmp_path):
    assert resolve_workdir(f"file://{tmp_path}/w", tmp_path / "elsewhere") == tmp_path / "w"
    assert resolve_workdir(f"file://localhost{tmp_path}/w", tmp_path) == tmp_path / "w"
    assert resolve_workdir("rel/w", tmp_path) == tmp_path / "rel" / "w"


def test_object_storage_urls_are_locations_and_unknown_schemes_are_refused(tmp_path):
    from lfgraph.store.objectfs import RemoteLocation

    assert resolve_workdir("memory://b/demo/", tmp_path) == RemoteLocation("memory://b/demo")
    with pytest.raises(UnsupportedWorkdir, match=r"^nosuch://bucket/demo: unknown protocol nosuch://"):
        resolve_workdir("nosuch://bucket/demo", tmp_path)


def test_run_with_an_unknown_scheme_fails_at_once_and_writes_nothing(toy_project, monkeypatch, capsys):
    monkeypatch.chdir(toy_project)
    before = sorted(p.name for p in toy_project.iterdir())
    code = main(["run", str(toy_project / "pipeline.yaml"), "--workdir", "nosuch://bucket/demo", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--workdir nosuch://bucket/demo: unknown protocol nosuch://" in err and "nothing was run" in err
    assert sorted(p.name for p in toy_project.iterdir()) == before  # no nosuch: folder, no work/


def test_run_with_a_file_url_workdir_writes_there(toy_project, tmp_path, monkeypatch):
    monkeypatch.chdir(toy_project)
    target = tmp_path / "via-url"
    assert main(["run", str(toy_project / "pipeline.yaml"), "--workdir", f"file://{target}", "--no-progress"]) == 0
    assert (target / "cap-a" / "mean.zarr" / "zarr.json").is_file()
    assert not (toy_project / "file:").exists()


def test_a_url_workdir_in_the_yaml_is_a_located_error(toy_project, monkeypatch, capsys):
    monkeypatch.chdir(toy_project)
    pipeline = toy_project / "pipeline.yaml"
    text = pipeline.read_text()
    assert "workdir: work" in text
    pipeline.write_text(text.replace("workdir: work", "workdir: nosuch://bucket/prefix"))
    assert main(["validate", str(pipeline)]) == 2
    err = capsys.readouterr().err
    line = 1 + [i for i, l in enumerate(text.splitlines()) if l.startswith("workdir:")][0]
    assert f"pipeline.yaml:{line}:" in err and "workdir: nosuch://bucket/prefix: unknown protocol nosuch://" in err
    assert not (toy_project / "nosuch:").exists()
