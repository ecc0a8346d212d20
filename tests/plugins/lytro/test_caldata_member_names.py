"""A caldata tar whose members have absolute names or ``..`` is refused up front naming the tar and the
member (issue 17, item 8) — before: it passed the up-front checks, then failed blaming the capture with a
pathlib message."""

from __future__ import annotations

import io
import json
import tarfile

import pytest

from lfgraph.cli import main
from lfgraph_plugins.lytro.caldata import read_member, scan_caldata, unsafe_member


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """A small synthetic Illum capture and its white image (RAW + TXT bytes)."""
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytroParams, resolve_camera

    root = tmp_path_factory.mktemp("caldata")
    params = SyntheticLytroParams(size=(24, 32))
    paths = write_synthetic_capture(root / "cam", resolve_camera(params), params.scene, ideal_lf=False)
    return {"root": root, "lfr": paths["lfr"], "raw": paths["white_raw"].read_bytes(),
            "txt": paths["white_txt"].read_bytes(), "serial": json.loads(paths["ground_truth"].read_text())
            ["camera"]["serial"]}


def _tar(path, members: dict[str, bytes]):
    with tarfile.open(path, "w") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


@pytest.mark.parametrize("prefix, why", [("/unitdata/", "an absolute name"), ("unitdata/../../", "a '..' component")])
def test_decode_refuses_the_tar_naming_the_member(capture, capsys, prefix, why):
    tar = _tar(capture["root"] / f"caldata-{capture['serial']}-{len(prefix)}.tar",
               {"unitdata/cal_file_manifest.json": b"{}", f"{prefix}MOD_0001.RAW": capture["raw"],
                f"{prefix}MOD_0001.TXT": capture["txt"]})
    out = capture["root"] / f"out-{len(prefix)}"
    code = main(["decode", str(capture["lfr"]), "--white", str(tar), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{tar}: member '{prefix}MOD_0001.RAW' has {why}" in err or f"{tar}: member '{prefix}MOD_0001.TXT' has {why}" in err
    assert "relative names such as unitdata/MOD_0000.RAW" in err
    assert "nothing was run" in err and not out.exists()


def test_scan_and_read_refuse_unsafe_names_without_reading(tmp_path):
    tar = _tar(tmp_path / "caldata-x.tar", {"unitdata/MOD_0000.RAW": b"x", "/etc/MOD_0001.TXT": b"{}"})
    with pytest.raises(ValueError, match=r"caldata-x.tar: member '/etc/MOD_0001.TXT' has an absolute name"):
        scan_caldata(tar)
    with pytest.raises(ValueError, match=r"member '../secret' has a '..' component"):
        read_member(tar, "../secret")


def test_the_camera_layout_is_safe():
    assert unsafe_member("unitdata/MOD_0000.RAW") == "" and unsafe_member("B5143301610/MOD_0012.TXT") == ""
    assert unsafe_member("a..b/MOD.RAW") == ""  # '..' inside a name is not a parent step
    assert unsafe_member("C:/x.RAW") == "an absolute name" and unsafe_member("x/../../y") == "a '..' component"
