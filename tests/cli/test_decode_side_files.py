"""``lfgraph decode`` run again after a view PNG was deleted and another corrupted (issue 17):
the views node is recomputed (one line naming the file), exit 0, every view back and decodable,
byte for byte the first decode's."""

import cv2
import pytest

from lfgraph.cli import main

from capture_facts import N_VIEWS

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")


def test_decode_again_recomputes_deleted_and_corrupted_views(capture, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["decode", str(capture["lfr"]), "--white", str(capture["tar"]), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    capsys.readouterr()
    folder = out / "capture" / "views.files"
    first = {p.name: p.read_bytes() for p in folder.glob("*.png")}
    assert len(first) == N_VIEWS * N_VIEWS  # the camera's views, as the synthetic camera makes them
    gone, bad = "view_03_10.png", "view_07_07.png"
    (folder / gone).unlink()
    data = bytearray((folder / bad).read_bytes())
    data[len(data) // 2:len(data) // 2 + 64] = bytes(64)  # same size, bytes changed
    (folder / bad).write_bytes(bytes(data))
    assert (folder / bad).stat().st_size == len(first[bad])

    code = main(argv)
    text = capsys.readouterr()
    assert code == 0, text.out + text.err
    # the first file found wrong, in name order, is named; one line for the node
    assert f"recomputing views of capture: views.files/{gone} missing" in text.err
    assert text.err.count("recomputing") == 1
    now = {p.name: p.read_bytes() for p in folder.glob("*.png")}
    assert now == first, "every view back, byte for byte the first decode's"
    for name in (gone, bad):
        assert cv2.imread(str(folder / name)) is not None, name

    assert main(argv) == 0  # untouched now: reused, nothing said
    assert "recomputing" not in capsys.readouterr().err
