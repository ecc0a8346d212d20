"""lfgraph never deletes what it did not write: workdir, store and side-file markers.

Each hostile layout is made by the test (a user's file where lfgraph would write); the run must
stop with an error naming the path, exit non-zero and leave every byte as it was.
"""

import os
from pathlib import Path

import pytest

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER
from lfgraph.store.ownership import WorkdirRefused, prepare_workdir


def _run(proj, capsys, *extra):
    code = main(["run", str(proj / "pipeline.yaml"), "--no-progress", "--captures", "cap-a", *extra])
    out = capsys.readouterr()
    return code, out.out + out.err


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _with_note(proj, text="first"):
    pipeline = proj / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text().split("  note:")[0] +
                        f"  note:\n    plugin: toy-note\n    inputs: {{lf: source}}\n    params: {{text: {text}}}\n")


def test_a_users_file_in_a_side_file_folder_stops_the_run_untouched(toy_project, capsys):
    _with_note(toy_project)
    assert _run(toy_project, capsys)[0] == 0
    folder = toy_project / "work" / "cap-a" / "note.files"
    assert (folder / "note.txt").read_text() == "first" and (folder / MARKER).exists()
    (folder / "my-notes.txt").write_text("the user's own words")
    _with_note(toy_project, "second")  # note must be recomputed: its folder would be replaced
    before = _tree(toy_project / "work")
    code, text = _run(toy_project, capsys)
    assert code == 2, text
    assert f"{folder / 'my-notes.txt'}: not written by lfgraph" in text
    assert "nothing was run" in text
    assert _tree(toy_project / "work") == before, "nothing was touched"


@pytest.mark.parametrize("layout", ["user folder named .files", "plain file named .zarr",
                                    "plain folder named .zarr", "symlink named .zarr"])
def test_a_path_lfgraph_did_not_write_stops_the_run_untouched(toy_project, capsys, tmp_path, layout):
    assert _run(toy_project, capsys)[0] == 0
    cap = toy_project / "work" / "cap-a"
    if layout == "user folder named .files":
        path = cap / "scaled.files"
        path.mkdir()
        (path / "photo.jpg").write_bytes(b"\xff\xd8 my photo")
        expected = f"{path}: a folder without lfgraph's marker ({MARKER}; no zarr metadata): not written by lfgraph"
    else:
        path = cap / "scaled.zarr"
        import shutil

        shutil.rmtree(path)
        if layout == "plain file named .zarr":
            path.write_text("my thesis, chapter 3")
            expected = f"{path}: a file lfgraph did not write"
        elif layout == "plain folder named .zarr":
            path.mkdir()
            (path / "data.bin").write_bytes(b"\1\2\3")
            expected = f"{path}: a folder without lfgraph's marker ({MARKER}; no zarr metadata)"
        else:
            (tmp_path / "elsewhere").mkdir()
            (tmp_path / "elsewhere" / "keep.txt").write_text("keep")
            path.symlink_to(tmp_path / "elsewhere")
            expected = f"{path}: a symlink lfgraph did not make"
    before = _tree(toy_project)
    code, text = _run(toy_project, capsys, "--force")
    assert code == 2, text
    assert expected in text and "move it away or delete it" in text, text
    assert _tree(toy_project) == before, "nothing was touched"
    if layout == "symlink named .zarr":
        assert (tmp_path / "elsewhere" / "keep.txt").read_text() == "keep"


@pytest.mark.parametrize("workdir", ["/", "/etc", "/usr/share"])
def test_a_system_folder_is_never_a_workdir(workdir):
    with pytest.raises(WorkdirRefused, match=f"^{workdir}: (a system folder|inside the system folder)"):
        prepare_workdir(Path(workdir))


def test_the_cli_refuses_a_system_workdir_before_writing(toy_project, capsys):
    code, text = _run(toy_project, capsys, "--workdir", "/etc")
    assert code == 2 and "error: /etc: inside the system folder /etc; lfgraph never writes there" in text
    assert not os.path.exists("/etc/cap-a")


def test_a_non_empty_workdir_without_marker_needs_claim_workdir(toy_project, capsys):
    work = toy_project / "work"
    work.mkdir()
    (work / "old-results.csv").write_text("a,b\n1,2\n")
    code, text = _run(toy_project, capsys)
    assert code == 2, text
    assert f"{work}: a non-empty folder without lfgraph's workdir marker" in text and "--claim-workdir" in text
    assert sorted(p.name for p in work.iterdir()) == ["old-results.csv"]
    code, text = _run(toy_project, capsys, "--claim-workdir")
    assert code == 0, text
    assert (work / "old-results.csv").read_text() == "a,b\n1,2\n" and (work / MARKER).exists()
    assert _run(toy_project, capsys)[0] == 0, "a marked workdir needs no flag"


def test_a_users_results_csv_in_a_claimed_workdir_is_never_overwritten(toy_project, capsys):
    work = toy_project / "work"
    work.mkdir()
    (work / "results.csv").write_text("my own table\n")
    code, text = _run(toy_project, capsys, "--claim-workdir")
    assert code == 2 and f"{work / 'results.csv'}: not written by lfgraph" in text, text
    assert (work / "results.csv").read_text() == "my own table\n"
    (work / "results.csv").unlink()
    assert _run(toy_project, capsys, "--claim-workdir")[0] == 0
    assert _run(toy_project, capsys)[0] == 0, "its own results.csv lfgraph rewrites"
    assert (work / "results.csv").read_text().startswith("capture,")
