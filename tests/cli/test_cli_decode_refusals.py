"""``lfgraph decode`` refuses, before anything is written into ``--out``: absurd or malformed
``--refocus``, a ``--out`` folder of the user's own files; and never gives one capture's output
folder to another capture with the same file stem."""

import shutil

import pytest

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER
from lfgraph.params import MAX_ABS_ALPHA, MAX_ALPHAS
from lfgraph_plugins.recipes.decode_inputs import decoded_before, name_captures


def _refused(argv, capsys) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "nothing was run." in err
    return err


@pytest.mark.parametrize(("text", "message"), [
    ("1,,2", "an empty item"),
    ("0.5,", "an empty item"),
    ("nan,0", f"nan is not a finite α within ±{MAX_ABS_ALPHA:g}"),
    ("-inf:0:0.1", f"-inf is not a finite α within ±{MAX_ABS_ALPHA:g}"),
    ("1e9", f"1e9 is not a finite α within ±{MAX_ABS_ALPHA:g}"),
    ("-10:10:0.002", f"-10.0:10.0:0.002 holds 10001 α values, at most {MAX_ALPHAS}"),  # (20 / 0.002) + 1
    ("-100:100:0.001", f"holds 200001 α values, at most {MAX_ALPHAS}"),
    ("0:1:0", "greater than 0"),
    ("1:0:0.1", "stop (0.0) is below start (1.0)"),
    ("1:2", "a range is START:STOP:STEP (3 numbers), got 2 parts"),
    (",".join(["0.5"] * (MAX_ALPHAS + 1)), f"{MAX_ALPHAS + 1} α values, at most {MAX_ALPHAS}"),
])
def test_refocus_is_bounded_and_checked_before_out_is_written(capture, tmp_path, capsys, text, message):
    out = tmp_path / "o"
    err = _refused(["decode", str(capture["lfr"]), "--white", str(capture["tar"]), "--out", str(out),
                    f"--refocus={text}"], capsys)
    assert "error: --refocus '" in err and message in err, err
    assert not out.exists()  # refused before --out was made


def test_out_holding_the_users_files_is_refused_with_advice_decode_accepts(capture, tmp_path, capsys):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_bytes(b"\xff\xd8 mine")
    err = _refused(["decode", str(capture["lfr"]), "--white", str(capture["tar"]), "--out", str(out)], capsys)
    assert f"--out {out}: a folder that holds files lfgraph did not write (no {MARKER})" in err
    assert f"--out {out / 'decoded'}" in err
    assert "--workdir" not in err and "--claim-workdir" not in err  # options of lfgraph run, not of decode
    assert sorted(p.name for p in out.iterdir()) == ["holiday.jpg"]
    assert (out / "holiday.jpg").read_bytes() == b"\xff\xd8 mine"


def test_a_capture_keeps_its_name_and_another_with_its_stem_gets_its_own(tmp_path):
    day1, day2 = tmp_path / "day1" / "IMG_0001.LFR", tmp_path / "day2" / "IMG_0001.LFR"
    for p in (day1, day2):
        p.parent.mkdir()
        p.write_bytes(b"x")
    taken = {"IMG_0001": str(day1)}
    names = [c.name for c in name_captures([(day2, "r"), (day1, "r")], taken)]
    assert names == ["IMG_0001-2", "IMG_0001"]  # day1 keeps the folder it has; day2 never takes it
    assert [c.name for c in name_captures([(day2, "r")], {**taken, "IMG_0001-2": "/elsewhere/IMG_0001.LFR"})] \
        == ["IMG_0001-3"]
    assert [c.name for c in name_captures([(day1, "r"), (day2, "r")], {})] == ["IMG_0001", "IMG_0001-2"]


def test_an_unrecorded_capture_folder_in_out_is_never_taken(tmp_path):
    out = tmp_path / "out"
    (out / "IMG_0001").mkdir(parents=True)  # e.g. left by lfgraph run of another pipeline in this workdir
    (out / "_groups").mkdir()
    taken = decoded_before(out)
    assert taken == {"IMG_0001": ""}
    capture = tmp_path / "IMG_0001.LFR"
    capture.write_bytes(b"x")
    assert [c.name for c in name_captures([(capture, "r")], taken)] == ["IMG_0001-2"]


def test_decode_into_an_out_holding_another_capture_of_that_name(decoded, capture, tmp_path, capsys):
    out = decoded["out"]
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    other = tmp_path / "card2" / capture["lfr"].name  # the camera restarted its numbering
    other.parent.mkdir()
    shutil.copyfile(capture["lfr"], other)
    stem = capture["lfr"].stem
    argv = ["decode", str(other), "--white", str(capture["tar"]), "--out", str(out), "--print-pipeline"]
    assert main(argv) == 0
    printed = capsys.readouterr()
    assert (f"note: {other} is decoded into {out / (stem + '-2')}/: {out / stem}/ holds another capture with the "
            f"same name, {capture['lfr']}") in printed.err
    assert f"\n  {stem}-2:\n    description: {other} (lfgraph decode)" in printed.out
    assert main(["decode", str(capture["lfr"]), "--white", str(capture["tar"]), "--out", str(out),
                 "--print-pipeline"]) == 0  # the first capture keeps its folder
    printed = capsys.readouterr()
    assert f"\n  {stem}:\n    description: {capture['lfr']} (lfgraph decode)" in printed.out
    assert "note:" not in printed.err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before  # --print-pipeline writes nothing
