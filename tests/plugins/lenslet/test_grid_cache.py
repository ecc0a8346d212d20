"""The white-image grid database (plugins/lfgraph_plugins/lenslet/grid_cache.py): one estimate
per white image, reused by content, across captures and workers of one workdir."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from lfgraph_plugins.lenslet import grid_cache
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.render import render_irradiance, to_digital


@pytest.fixture(scope="module")
def white():
    cam = camera_for_lenslets(16, 20)
    _, e = render_irradiance(cam, None)
    return to_digital(cam, e, exposure=0.8, noise=False, seed=0, stream=1), optics(cam).grid


@pytest.fixture
def counted(monkeypatch):
    calls = []
    real = grid_cache.estimate_grid

    def counting(image, **kw):
        calls.append(kw)
        return real(image, **kw)

    monkeypatch.setattr(grid_cache, "estimate_grid", counting)
    return calls


def test_estimated_once_per_white_image_and_reused_by_content(tmp_path, white, counted):
    image, truth = white
    first, hit1 = grid_cache.cached_estimate(image, cache_dir=tmp_path)
    again, hit2 = grid_cache.cached_estimate(image.copy(), cache_dir=tmp_path)  # same content, other array
    assert (hit1, hit2) == (False, True) and len(counted) == 1
    assert again.model == first.model and np.array_equal(again.centres, first.centres)
    assert np.array_equal(again.index, first.index) and np.array_equal(again.inlier, first.inlier)
    assert again.residual_rms == first.residual_rms and again.notes == first.notes
    # the reused grid is the camera's (true lattice from the synthetic camera's parameters)
    assert abs(again.model.pitch_x - truth.pitch_x) < 0.01 and abs(again.model.rotation - truth.rotation) < 1e-3
    # another white image (one pixel changed) or other parameters: their own entries
    other = image.copy()
    other[5, 5] += 1
    assert grid_cache.cached_estimate(other, cache_dir=tmp_path)[1] is False
    assert grid_cache.cached_estimate(image, cache_dir=tmp_path, kind="hex")[1] is False
    assert len(counted) == 3 and len(list((tmp_path / grid_cache.CACHE_FOLDER).glob("*.npz"))) == 3


def test_damaged_entry_is_re_estimated_and_no_cache_dir_writes_nothing(tmp_path, white, counted):
    image, _ = white
    est, _ = grid_cache.cached_estimate(image, cache_dir=tmp_path)
    (entry,) = (tmp_path / grid_cache.CACHE_FOLDER).glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    again, hit = grid_cache.cached_estimate(image, cache_dir=tmp_path)
    assert hit is False and again.model == est.model and len(counted) == 2
    assert grid_cache.cached_estimate(image, cache_dir=tmp_path)[1] is True  # replaced by a good entry
    bare = tmp_path / "bare"
    assert grid_cache.cached_estimate(image, cache_dir=None)[1] is False and not bare.exists()


def test_failed_estimate_is_not_cached(tmp_path, counted):
    flat = np.full((64, 64), 500, np.uint16)
    for _ in range(2):
        with pytest.raises(ValueError, match="flat: no lenslet grid could be found: the image is constant"):
            grid_cache.cached_estimate(flat, cache_dir=tmp_path, what="flat")
    assert len(counted) == 2 and not list((tmp_path / grid_cache.CACHE_FOLDER).glob("*.npz"))


def test_a_batch_sharing_one_white_image_estimates_its_grid_once(tmp_path):
    """Three synthetic captures (seeds differ, the noise-free white image is the same) decoded
    on two threads in one run: one estimate, the other captures read it from the database."""
    from lfgraph.cli import main

    cat = tmp_path / "catalog.yaml"
    cat.write_text(textwrap.dedent("""\
        captures:
          a: {driver: synthetic-lytro, args: {size: [12, 16], seed: 0, ideal_lf: false}}
          b: {driver: synthetic-lytro, args: {size: [12, 16], seed: 1, ideal_lf: false}}
          c: {driver: synthetic-lytro, args: {size: [12, 16], seed: 2, ideal_lf: false}}
        """))
    pipe = tmp_path / "p.yaml"
    pipe.write_text(textwrap.dedent(f"""\
        catalog: {cat}
        workdir: {tmp_path / 'work'}
        stages:
          decode: {{plugin: lenslet-decode, inputs: {{raw: source}}, params: {{contact_sheet: false}}}}
        """))
    assert main(["run", str(pipe), "--workers", "2", "--scheduler", "threads"]) == 0
    import xarray as xr

    sources = [xr.open_zarr(tmp_path / "work" / c / "decode.zarr").attrs["decode"]["grid_source"] for c in "abc"]
    assert sorted(sources) == ["estimated from 'white'", "grid cache from 'white'", "grid cache from 'white'"]
    entries = list((tmp_path / "work" / ".lfgraph-cache" / grid_cache.CACHE_FOLDER).glob("*.npz"))
    assert len(entries) == 1


def test_decode_reads_each_input_array_once_when_it_estimates_the_grid(tmp_path, white):
    """A lazily opened input store re-reads (and re-verifies) an array on every access: the decode
    stage must read the white image once for the database key and the decode."""
    import xarray as xr
    from xarray.backends import BackendArray
    from xarray.core import indexing

    from lfgraph import StageContext
    from lfgraph_plugins.decode.stage import LensletDecode

    image, truth = white
    reads = {"raw": 0, "white": 0}

    class Counting(BackendArray):
        def __init__(self, name, data):
            self.name, self.data, self.shape, self.dtype = name, data, data.shape, data.dtype

        def __getitem__(self, key):
            return indexing.explicit_indexing_adapter(key, self.shape, indexing.IndexingSupport.BASIC, self._raw)

        def _raw(self, key):
            reads[self.name] += 1
            return self.data[key]

    def lazy(name, data):
        return xr.Variable(("row", "col"), indexing.LazilyIndexedArray(Counting(name, data)))

    ds = xr.Dataset({"raw": lazy("raw", image), "white": lazy("white", image)},
                    attrs={"bayer_pattern": "mono", "lenslet_hint": {"kind": "hex", "pitch": truth.pitch_x}})
    ctx = StageContext(capture="c", node="decode", artifact_dir=tmp_path / "art", cache_dir=tmp_path / "cache")
    out = LensletDecode().run({"raw": ds}, LensletDecode.Params(n_views=5, contact_sheet=False), ctx)
    assert out.attrs["decode"]["grid_source"] == "estimated from 'white'"
    assert reads == {"raw": 1, "white": 1}


def test_close_pair_check_agrees_with_a_kd_tree():
    """The estimator skips de-duplication when no two centres are close: its cell-binned check
    must find a pair exactly when scipy's k-d tree does (points on cell borders included)."""
    from scipy.spatial import cKDTree

    from lfgraph_plugins.lenslet.estimate import _any_close

    rng = np.random.default_rng(3)
    found = 0
    for trial in range(400):
        n, r = int(rng.integers(2, 40)), float(rng.uniform(0.5, 8.0))
        pts = rng.uniform(-40, 40, (n, 2))
        if trial % 3 == 0:
            pts = np.round(pts / r) * r  # on the cell grid: distances exactly r, cells' edges
        truth = len(cKDTree(pts).query_pairs(r)) > 0
        found += truth
        assert _any_close(pts, r) == truth, (trial, r)
    assert 50 < found < 350  # both outcomes exercised
