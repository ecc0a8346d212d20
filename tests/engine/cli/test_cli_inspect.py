"""`lfgraph inspect` and `lfgraph catalog` on real stores and catalogs."""

from lfgraph.cli import main


def test_inspect_shows_dims_chunks_attrs_and_provenance(toy_project, capsys):
    assert main(["run", str(toy_project / "pipeline.yaml"), "--no-progress"]) == 0
    capsys.readouterr()
    store = toy_project / "work" / "cap-a" / "scaled.zarr"
    assert main(["inspect", str(store)]) == 0
    out = capsys.readouterr().out
    assert f"{store}: complete" in out
    assert "dims: u=3, v=3, y=8, x=10, channel=1" in out
    assert "lf('u', 'v', 'y', 'x', 'channel') float32 shape (3, 3, 8, 10, 1) chunks (1, 1, 8, 10, 1)" in out
    assert '@lfgraph:stage: toy-scale' in out and '@lfgraph:params: {"factor":3.0}' in out
    assert '"node": "source"' in out


def test_inspect_of_a_non_store_fails(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nothing.zarr")]) == 1
    assert "not a zarr store" in capsys.readouterr().err


def test_catalog_lists_captures_with_templated_paths(toy_project, capsys):
    cat = toy_project / "catalog.yaml"
    cat.write_text(cat.read_text() + "  cap-file:\n    driver: toy-ramp\n    description: d\n"
                   "    args: {seed: 9}\n    metadata: {rois: {a: [0, 1, 0, 1]}}\n")
    assert main(["catalog", str(cat)]) == 0
    out = capsys.readouterr().out
    assert "cap-a: driver toy-ramp — first" in out and "metadata: rois" in out
