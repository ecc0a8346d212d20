"""Tests of the tutorial plugin: the kernels alone, then the reader and stage through lfgraph run.

Truth comes from outside the code under test: a light field built here by a formula (a bright
dot at x = x0 + d·v, y = y0 + d·u), written as a mosaic the way the camera would.
"""

import subprocess
import sys

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph_mosaic.epi import horizontal_epi
from lfgraph_mosaic.mosaic import split_mosaic

NU, NV, H, W = 3, 5, 12, 16
D, Y0, X0 = 2, 6, 4  # the dot's disparity (px per view) and its place in the centre view


def dot_light_field() -> np.ndarray:
    """(u, v, y, x, channel) with one white dot per view, moving D px per view step."""
    lf = np.zeros((NU, NV, H, W, 3), np.float32)
    for iu, u in enumerate(range(-(NU // 2), NU // 2 + 1)):
        for iv, v in enumerate(range(-(NV // 2), NV // 2 + 1)):
            lf[iu, iv, Y0 + D * u, X0 + 4 + D * v, :] = 1.0
    lf[..., 1] *= 0.5  # channels differ, so a swapped channel order shows
    return lf


def mosaic_of(lf: np.ndarray) -> np.ndarray:
    """Tile the views row by row, view (0, 0) top left (written here, not by the plugin)."""
    return np.concatenate([np.concatenate(list(row), axis=1) for row in lf], axis=0)


def test_split_mosaic_undoes_the_tiling():
    lf = dot_light_field()
    assert np.array_equal(split_mosaic(mosaic_of(lf), views=(NU, NV)), lf)


def test_a_mosaic_that_does_not_divide_is_refused():
    with pytest.raises(ValueError, match=r"17×12 image does not divide into 5×3"):
        split_mosaic(np.zeros((12, 17, 3)), views=(NU, NV))


def test_the_epi_line_has_the_dot_s_disparity_as_slope():
    epi = horizontal_epi(dot_light_field(), u_index=NU // 2, row=Y0)
    columns = epi[:, :, 0].argmax(axis=1)
    assert list(columns) == [X0 + 4 + D * v for v in range(-(NV // 2), NV // 2 + 1)]


def write_project(tmp_path, image, *, views=(NU, NV), command="run"):
    cv2.imwrite(str(tmp_path / "capture.png"), image)
    (tmp_path / "catalog.yaml").write_text(
        "captures:\n  dots:\n    driver: mosaic\n"
        f"    args: {{path: capture.png, views: [{views[0]}, {views[1]}]}}\n")
    (tmp_path / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        f"  epi:\n    plugin: epi\n    inputs: {{lf: source}}\n    params: {{row: {Y0}}}\n")
    extra = ["--no-progress"] if command == "run" else []
    return subprocess.run([sys.executable, "-m", "lfgraph", command, str(tmp_path / "pipeline.yaml"), *extra],
                          capture_output=True, text=True, cwd=tmp_path)


def test_lfgraph_run_reads_the_mosaic_and_writes_the_epi(tmp_path):
    lf = dot_light_field()
    rgb16 = np.round(mosaic_of(lf) * 65535).astype(np.uint16)
    done = write_project(tmp_path, rgb16[:, :, ::-1])  # OpenCV writes BGR
    assert done.returncode == 0, done.stderr
    epi = xr.open_zarr(tmp_path / "work" / "dots" / "epi.zarr")["epi"].values
    np.testing.assert_allclose(epi, lf[NU // 2, :, Y0], atol=1 / 65535)


def test_a_bad_mosaic_is_one_error_naming_the_file(tmp_path):
    done = write_project(tmp_path, np.zeros((12, 17, 3), np.uint8))
    assert done.returncode == 1
    assert "capture.png: a 17×12 image does not divide into 5×3 equal views" in done.stdout + done.stderr
    assert not (tmp_path / "work" / "dots" / "epi.zarr").exists()


def test_a_bad_catalog_entry_is_a_located_config_error(tmp_path):
    done = write_project(tmp_path, np.zeros((12, 16, 3), np.uint8), views=(0, NV), command="validate")
    assert done.returncode == 2
    assert "catalog.yaml:4:" in done.stderr and "views" in done.stderr and "greater than or equal to 1" in done.stderr
