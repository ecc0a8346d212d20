"""End to end: pipelines/raw-decode.yaml on the real raw lenslet captures (figure "Real decodes").

The pipeline runs through the CLI on a reduced selection — the plenoptomos letters, the two
napari-LF microscope captures and one Lytro F01 JPEG (IMG_1; the other four take the same path)
— with the catalog entries of data-catalog.yaml, their shared-data paths pointed at
``lfgraph.testing.shared_data_root()``. The stores are then read back with xarray:

* the central view is sharper (exposure-free Tenengrad) than the naive per-lenslet average,
  except on the letters, which lie at the captured focal plane: there the two are equal (the
  decode does not blur; it cannot be sharper), which is what is asserted;
* the α search finds one stable α on the letters (two ROIs agree within 0.1, away from the
  grid's ends) and orders the F01's near and far objects (α grows with distance);
* contact sheets (views, comparison, refocused images) and sharpness plots are valid PNGs.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import xarray as xr
import yaml

from lfgraph.testing import shared_data, shared_data_root

ROOT = Path(__file__).resolve().parents[1]
PIPELINE = ROOT / "pipelines" / "raw-decode.yaml"
CATALOG = ROOT / "data-catalog.yaml"
SHARED_PREFIX = "{{ CATALOG_DIR }}/../shared/data"
SOURCES = ["plenoptomos-letters", "napari-lf-guv", "napari-lf-seaurchin", "f01-tao-img1"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# measured ratios (central / naive) 1.00, 1.65, 1.05, 1.46: asserted with margin
MIN_RATIO = {"napari-lf-guv": 1.3, "napari-lf-seaurchin": 1.02, "f01-tao-img1": 1.3}


def _rebase(value, root: str):
    if isinstance(value, str):
        return value.replace(SHARED_PREFIX, root)
    if isinstance(value, dict):
        return {k: _rebase(v, root) for k, v in value.items()}
    if isinstance(value, list):
        return [_rebase(v, root) for v in value]
    return value


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    for folder in ("raw_plenoptomos_letters_ULF_M1", "raw_napari_lf_microscopy", "raw_tao2013_lytroF01_lenslet_jpeg"):
        shared_data(folder)
    from lfgraph.cli import main

    tmp = tmp_path_factory.mktemp("raw_decode")
    catalog = yaml.safe_load(CATALOG.read_text())
    sources = {name: _rebase(catalog["captures"][name], str(shared_data_root())) for name in SOURCES}
    (tmp / "catalog.yaml").write_text(yaml.safe_dump({"captures": sources}, sort_keys=False, allow_unicode=True))
    pipeline = yaml.safe_load(PIPELINE.read_text())
    pipeline.update(catalog=str(tmp / "catalog.yaml"), captures=SOURCES)
    (tmp / "raw-decode.yaml").write_text(yaml.safe_dump(pipeline, sort_keys=False))
    work = tmp / "work"
    code = main(["run", str(tmp / "raw-decode.yaml"), "--workdir", str(work), "--no-progress"])
    return code, work, sources


def store(work: Path, capture: str, node: str) -> xr.Dataset:
    return xr.open_zarr(str(work / capture / f"{node}.zarr"))


def test_run_succeeds_with_per_camera_views(run):
    code, work, _ = run
    assert code == 0
    for capture in SOURCES:
        ds = store(work, capture, "decode")
        expected = 9 if capture.startswith("f01") else 15  # the catalog's n_views hint, not a pipeline param
        assert ds.sizes["u"] == ds.sizes["v"] == expected, capture
        assert ds.attrs["decode"]["n_views_source"] == "lenslet_hint"
        assert ds.attrs["lenslet_grid"]["kind"] == ("hex" if capture.startswith("f01") else "square")
    assert store(work, "f01-tao-img1", "decode").sizes["channel"] == 3  # BGGR from the catalog


@pytest.mark.parametrize("capture", sorted(MIN_RATIO))
def test_central_view_sharper_than_naive_average(run, capture):
    _, work, _ = run
    ds = store(work, capture, "naive")
    t = {k: float(ds["tenengrad"].sel(kind=k)) for k in ("central", "naive", "views_mean")}
    assert t["central"] > MIN_RATIO[capture] * t["naive"], t
    assert t["central"] > t["views_mean"], t  # the α = 0 refocus of the decoded views blurs as well
    assert ds.attrs["ratio_central_naive"] == pytest.approx(t["central"] / t["naive"])


def test_letters_at_focal_plane_central_equals_naive(run):
    """The letters lie at the captured focal plane (α ≈ 0): every micro-image is nearly uniform, so
    the naive average is as sharp as any view. The central view matches it — the decode does not
    blur — but is not sharper (measured ×1.00 over the lit area, ×1.01 / ×1.02 on the letters)."""
    _, work, _ = run
    ds = store(work, "plenoptomos-letters", "naive")
    ratio = ds.attrs["ratio_central_naive"]
    assert 0.97 < ratio < 1.05, ratio
    per_roi = ds["tenengrad_roi"]
    for roi in per_roi["roi"].values:
        c, n = float(per_roi.sel(roi=roi, kind="central")), float(per_roi.sel(roi=roi, kind="naive"))
        assert 0.97 * n < c < 1.1 * n, (roi, c, n)
    images = ds["images"].values
    y0, y1, x0, x1 = ds.attrs["region"]
    central, naive = images[0, y0:y1, x0:x1, 0], images[1, y0:y1, x0:x1, 0]
    assert np.corrcoef(central.ravel(), naive.ravel())[0, 1] > 0.98  # the same picture, lenslet for lenslet


def test_letters_alpha_is_stable(run):
    _, work, sources = run
    ds = store(work, "plenoptomos-letters", "search")
    names = [str(r) for r in ds["roi"].values]
    assert set(names) == set(sources["plenoptomos-letters"]["metadata"]["rois"]) and len(names) >= 2
    alphas = ds["alpha"].values
    step = float(np.median(np.diff(alphas)))
    found = ds["alpha_refined"].values
    assert np.ptp(found) <= 0.1, dict(zip(names, found))
    assert np.all(found > alphas[0] + step) and np.all(found < alphas[-1] - step)  # not at the grid's ends
    for name in names:
        curve = ds["sharpness"].sel(roi=name).values
        assert 0 < int(np.argmax(curve)) < len(curve) - 1 and curve.max() > 2 * curve.min(), name
    assert abs(float(np.mean(found))) < 0.1  # the captured focal plane


def test_f01_near_and_far_objects_order_by_alpha(run):
    _, work, sources = run
    ds = store(work, "f01-tao-img1", "search")
    order = sources["f01-tao-img1"]["metadata"]["depth_order"]
    found = [float(ds["alpha_refined"].sel(roi=name)) for name in order]
    alphas = ds["alpha"].values
    assert all(alphas[0] < a < alphas[-1] for a in found), found
    assert all(b - a >= 0.5 for a, b in zip(found, found[1:])), dict(zip(order, found))  # lily ≈ −0.35, trees ≈ +0.70


@pytest.mark.parametrize("capture", SOURCES)
def test_contact_sheets_are_valid_pngs(run, capture):
    _, work, _ = run
    listing = store(work, capture, "sheets")
    files = [str(f) for f in listing["file"].values]
    assert files == ["views.png", "compare.png", "refocused.png"]
    paths = [work / capture / "sheets.files" / f for f in files] + [work / capture / "plot.files" / "sharpness.png"]
    for path in paths:
        assert path.read_bytes()[:8] == PNG_MAGIC, path
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        assert image is not None and image.shape[0] > 50 and image.shape[1] > 50 and image.std() > 5, path
