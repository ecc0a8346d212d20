"""``xr.open_dataset(..., engine="lytro")`` and ``lfgraph.open``, round-tripped against the stores that
``lfgraph decode`` wrote for the same capture (the stages' own outputs)."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import lfgraph
from lfgraph.model import LF_DIMS

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")


def test_raw_capture_with_its_metadata(capture, decoded):
    ds = xr.open_dataset(capture["lfr"], engine="lytro")
    source = xr.open_zarr(decoded["out"] / "capture" / "source.zarr")
    assert ds["raw"].dims == ("row", "col") and ds["raw"].dtype == np.uint16
    np.testing.assert_array_equal(ds["raw"].values, source["raw"].values)
    assert ds.attrs["bayer_pattern"] == "GRBG" and ds.attrs["lens"]["zoomStep"] == -1040
    assert json.loads(ds.attrs["private_metadata"])["camera"]["serialNumber"] == "SYNTH-ILLUM-0001"
    # engine guessed from the extension / magic bytes
    assert list(xr.open_dataset(capture["lfr"]).data_vars) == ["raw"]


def test_decoded_light_field_is_the_decode_stage_output_decoded_on_first_read(capture, decoded, monkeypatch):
    from lfgraph_plugins.decode.stage import LensletDecode

    calls = []
    real = LensletDecode.run
    monkeypatch.setattr(LensletDecode, "run", lambda self, *a, **k: calls.append(1) or real(self, *a, **k))
    ds = xr.open_dataset(capture["lfr"], engine="lytro", white=capture["tar"], chunks={})
    store = xr.open_zarr(decoded["out"] / "capture" / "decode.zarr")
    assert ds["lf"].dims == LF_DIMS and ds["lf"].shape == store["lf"].shape  # known before decoding
    assert ds["lf"].chunks[:2] == ((1,) * 15, (1,) * 15)  # one view per chunk (dask), as preferred
    np.testing.assert_array_equal(ds["u"].values, np.arange(-7, 8))
    assert calls == []  # opening decoded nothing
    np.testing.assert_array_equal(ds["lf"].values, store["lf"].values)
    np.testing.assert_array_equal(ds["weight"].values, store["weight"].values)
    assert len(calls) == 1  # 450 chunks, one decode


def test_lfgraph_open_stores_and_captures(capture, decoded):
    store_path = decoded["out"] / "capture" / "decode.zarr"
    from_store = lfgraph.open(store_path)
    assert from_store["lf"].chunks is not None  # lazy, as written
    raw = lfgraph.open(capture["lfr"], white=capture["white_dir"])
    assert set(raw.data_vars) == {"raw", "white"} and raw.attrs["white_image"]["file"].endswith("MOD_0000.RAW")
    lf = lfgraph.open(capture["lfr"], white=capture["tar"], decode=True)
    np.testing.assert_array_equal(lf["lf"].values, from_store["lf"].values)
    with pytest.raises(ValueError, match="no installed reader can open it"):
        lfgraph.open(capture["white_dir"] / "MOD_0000.TXT")


def test_listing_engines_imports_no_kernel():
    probe = ("import sys, json, xarray as xr\n"
             "engines = xr.backends.list_engines()\n"
             "print(json.dumps({'lytro': 'lytro' in engines, 'heavy': [m for m in "
             "('numba', 'cv2', 'scipy', 'skimage', 'matplotlib', 'lfgraph_plugins.lytro.capture') if m in sys.modules]}))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out == {"lytro": True, "heavy": []}
