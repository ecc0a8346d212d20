"""View orientation: u must move the image in y and v in x (lfgraph.model), for any reader."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from lfgraph import StageContext
from lfgraph.cli import main
from lfgraph.model import make_light_field
from lfgraph_plugins.views.orientation import check_orientation
from lfgraph.testing import shared_data
from lfgraph_plugins.readers.stage import Hci4dReader, ViewFolderReader
from lfgraph_plugins.views.orientation_stage import CheckOrientation, OrientationWarning

ROOT = Path(__file__).resolve().parents[3]
CATALOG = yaml.safe_load((ROOT / "data-catalog.yaml").read_text())["captures"]
CTX = StageContext(capture="cap", node="check")
F01_OLD_PATTERN = "IMG_0001_{frame:03d}_{row:02d}_{col:02d}.png"  # the entry before the fix


def _views(folder, pattern, **extra):
    reader = ViewFolderReader()
    return reader.run({}, reader.Params(path=str(folder), pattern=pattern, **extra), CTX)


def test_epinet_illum_is_row_first():
    args = CATALOG["epinet-illum-2067"]["args"]
    found = check_orientation(_views(shared_data("lytro_illum_decoded_epinet_2067"), args["pattern"]))
    assert found.verdict == "ok", found.describe()
    assert abs(found.u_motion[0]) > 0.5 and abs(found.v_motion[1]) > 0.5  # measured −0.88, −0.91 px per view


def test_hci_antinous_is_row_first():
    reader = Hci4dReader()
    ds = reader.run({}, reader.Params(path=str(shared_data("hci4d_antinous"))), CTX)
    found = check_orientation(ds)
    assert found.verdict == "ok", found.describe()


def test_f01_old_pattern_is_flagged_swapped_and_the_catalog_entry_is_row_first():
    folder = shared_data("lytro_F01_decoded_jaramillo_IMG_0001")
    old = check_orientation(_views(folder, F01_OLD_PATTERN))
    assert old.verdict == "swapped", old.describe()
    assert abs(old.u_motion[1]) > 0.4 and abs(old.u_motion[0]) < 0.05  # measured x +0.59, y 0.00
    fixed = check_orientation(_views(folder, CATALOG["f01-jaramillo-0001"]["args"]["pattern"]))
    assert fixed.verdict == "ok", fixed.describe()
    assert check_orientation(_views(folder, F01_OLD_PATTERN, transpose=True)).verdict == "ok"  # the reader's fix
    np.testing.assert_allclose(fixed.u_motion, old.v_motion, atol=1e-6)


def _scene(alpha: int = 1):
    """5×5 views of one smooth random texture, view (u, v) = texture moved by α·(u, v) (np.roll)."""
    import cv2

    tex = cv2.GaussianBlur(np.random.default_rng(0).random((64, 80)).astype(np.float32), (0, 0), 1.5)
    off = np.arange(5) - 2
    lf = np.stack([np.stack([np.roll(tex, (alpha * u, alpha * v), axis=(0, 1)) for v in off]) for u in off])
    return make_light_field(lf[..., None])


def test_stage_warns_naming_the_capture_the_motion_and_the_fix():
    ds = _scene()
    stage = CheckOrientation()
    out = stage.run({"lf": ds}, stage.Params(), StageContext(capture="scene", node="check"))
    assert out.attrs["orientation"] == "ok"
    np.testing.assert_allclose(out["motion"].sel(view_axis="u").values, [1.0, 0.0], atol=0.05)  # the shift written above
    np.testing.assert_allclose(out["motion"].sel(view_axis="v").values, [0.0, 1.0], atol=0.05)
    swapped = make_light_field(np.swapaxes(ds["lf"].values, 0, 1))
    with pytest.warns(OrientationWarning, match=r"capture 'bad-cam': stepping u moves the image by \(y [+-]0\.0\d+, "
                                                r"x \+\d\.\d+\).*transpose: true"):
        bad = stage.run({"lf": swapped}, stage.Params(), StageContext(capture="bad-cam", node="check"))
    assert bad.attrs["orientation"] == "swapped"
    assert stage.summarize(bad, CTX)[0].startswith("WARNING capture 'bad-cam'")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stage.run({"lf": make_light_field(np.ones((3, 3, 16, 16, 1), np.float32))}, stage.Params(), CTX)  # no parallax


def test_inspect_check_on_stores(tmp_path, capsys):
    ds = _scene()
    good, bad = tmp_path / "good.zarr", tmp_path / "bad.zarr"
    ds.drop_vars("channel").to_zarr(good, zarr_format=3, consolidated=False)
    make_light_field(np.swapaxes(ds["lf"].values, 0, 1)).drop_vars("channel").to_zarr(bad, zarr_format=3,
                                                                                     consolidated=False)
    assert main(["inspect", str(good), "--check"]) == 0
    assert re.search(r"orientation: stepping u moves the image by \(y \+(0\.9[5-9]|1\.0)\d*, x [+-]0\.0",
                     capsys.readouterr().out)  # the 1 px per view written in _scene
    assert main(["inspect", str(bad), "--check"]) == 1
    out = capsys.readouterr()
    assert ": swapped (u moves the image in x" in out.out and "transpose: true" in out.err


# flowers in front of the foliage (central view of IMG_0001); [y0, y1, x0, x1]
F01_ROIS = {"flower": [100, 150, 110, 200], "upper_flower": [35, 80, 70, 150],
            "foliage": [170, 240, 20, 100], "foliage_top": [5, 50, 170, 250]}


def test_f01_alpha_search_puts_the_flowers_before_the_foliage_with_the_fixed_entry():
    """README's α convention with the HCI sign: the nearer object is sharp at the lower α.

    Measured with the fixed entry: flowers 0.621, 0.623 < foliage 0.654, 0.691 (the parallax by
    phase correlation, tests/truth.py: 0.609, 0.613 < 0.631, 0.642). With the old pattern the
    upper flower comes out at −0.57: views loaded transposed give a meaningless α.
    """
    from truth import measured_disparity

    from lfgraph_plugins.alpha_search.stage import AlphaSearch

    folder = shared_data("lytro_F01_decoded_jaramillo_IMG_0001")
    stage = AlphaSearch()
    params = stage.Params.model_validate({"rois": F01_ROIS, "alpha": {"start": -2, "stop": 2, "step": 0.1}})
    found = {}
    for name, pattern in (("fixed", CATALOG["f01-jaramillo-0001"]["args"]["pattern"]), ("old", F01_OLD_PATTERN)):
        ds = _views(folder, pattern)
        out = stage.run({"lf": ds}, params, StageContext(capture="f01", node="search"))
        found[name] = {n: float(out["alpha_refined"].sel(roi=n)) for n in F01_ROIS}
    fixed = found["fixed"]
    assert max(fixed["flower"], fixed["upper_flower"]) < min(fixed["foliage"], fixed["foliage_top"]), fixed
    lf = _views(folder, CATALOG["f01-jaramillo-0001"]["args"]["pattern"])
    for name, roi in F01_ROIS.items():
        measured = measured_disparity(lf["lf"].values, lf["u"].values, lf["v"].values, roi)
        assert abs(fixed[name] - measured) <= 0.07, (name, fixed[name], measured)
    assert abs(found["old"]["upper_flower"] - fixed["upper_flower"]) > 0.5, found
