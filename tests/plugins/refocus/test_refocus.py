"""Tests of the shift-and-sum refocus kernel and the ``focal-stack`` stage."""

from __future__ import annotations

import functools

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi

from lfgraph import StageContext
from lfgraph.model import make_light_field, view_offsets
from lfgraph.params import AlphaRange
from lfgraph_plugins.refocus.grid import PAPER_ALPHA
from lfgraph_plugins.refocus.shift_sum import count_nonfinite, focal_stack, refocus
from lfgraph_plugins.refocus.stage import FocalStack


def _random_lf(nu, nv, ny=19, nx=27, nc=3, seed=0):
    rng = np.random.default_rng(seed)
    lf = rng.random((nu, nv, ny, nx, nc), dtype=np.float32)
    weight = rng.random((nu, nv, ny, nx), dtype=np.float32)
    return lf, weight


def _scipy_shift(img, dy, dx):
    """``img`` sampled at ``p + (dy, dx)``: scipy.ndimage.shift (exact bilinear, float64)."""
    # output[p] = input[p − s], so s = −(dy, dx)
    return ndi.shift(img, (-dy, -dx) + (0,) * (img.ndim - 2), order=1, mode="nearest")


def _cv2_shift(img, dy, dx):
    """The same with cv2.warpAffine(INTER_LINEAR, BORDER_REPLICATE), M = [[1,0,−dx],[0,1,−dy]]."""
    m = np.array([[1, 0, -dx], [0, 1, -dy]], np.float64)
    out = cv2.warpAffine(np.ascontiguousarray(img), m, img.shape[1::-1], flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(img.shape)


def _reference(lf, alphas, u, v, weight=None, *, shift, dtype):
    """Σ shift(w·L) / Σ shift(w), every view sampled at p + α·(u, v) by ``shift``, weights in ``dtype``."""
    nu, nv, ny, nx, nc = lf.shape
    w = np.ones((nu, nv, ny, nx), dtype) if weight is None else weight.astype(dtype)
    out = np.zeros((len(alphas), ny, nx, nc))
    for k, a in enumerate(alphas):
        num = np.zeros((ny, nx, nc))
        den = np.zeros((ny, nx))
        for i in range(nu):
            for j in range(nv):
                num += shift(lf[i, j] * w[i, j, :, :, None], a * u[i], a * v[j])
                den += shift(w[i, j], a * u[i], a * v[j])
        out[k] = np.where(den[..., None] >= 1e-6, num / np.maximum(den, 1e-300)[..., None], 0)
    return out


_scipy_reference = functools.partial(_reference, shift=_scipy_shift, dtype=np.float64)
_cv2_reference = functools.partial(_reference, shift=_cv2_shift, dtype=np.float32)


@pytest.mark.parametrize("views", [(3, 3), (4, 4), (5, 2)])
@pytest.mark.parametrize("weighted", [False, True])
def test_focal_stack_matches_scipy_bilinear_reference(views, weighted):
    lf, weight = _random_lf(*views)
    u, v = view_offsets(views[0]), view_offsets(views[1])
    # Arbitrary fractional α, α = 0 and shifts far beyond the 19×27 image (pure clamping).
    alphas = [-2.37, -0.61, 0.0, 0.29, 1.0, 13.7]
    w = weight if weighted else None
    stack, wsum = focal_stack(lf, alphas=alphas, u=u, v=v, weight=w)
    ref = _scipy_reference(lf, alphas, u, v, w)
    assert stack.dtype == np.float32 and stack.shape == (len(alphas),) + lf.shape[2:]
    assert np.max(np.abs(stack - ref)) < 1e-5
    if not weighted:
        assert np.all(wsum == views[0] * views[1])


@pytest.mark.parametrize("views", [(3, 3), (4, 4)])
@pytest.mark.parametrize("weighted", [False, True])
def test_focal_stack_matches_cv2_warp_affine(views, weighted):
    """OpenCV < 4.11 rounds sample positions to 1/32 px (5.x interpolates in float): α that are
    multiples of 1/16 make both exact (view offsets are integers or half-integers)."""
    lf, weight = _random_lf(*views, seed=1)
    u, v = view_offsets(views[0]), view_offsets(views[1])
    alphas = [-1.6875, -0.5, 0.3125, 0.875, 2.0625]
    w = weight if weighted else None
    stack, _ = focal_stack(lf, alphas=alphas, u=u, v=v, weight=w)
    assert np.max(np.abs(stack - _cv2_reference(lf, alphas, u, v, w))) < 1e-5


def test_sign_a_point_displaced_by_d_per_view_is_sharp_at_alpha_d():
    """A bright dot at p in the centre view and p + d·(u, v) in view (u, v) refocuses to one
    full-intensity pixel at α = d and spreads out at α = −d."""
    n, d = 5, 2.0
    u = view_offsets(n)
    lf = np.zeros((n, n, 31, 33, 1), np.float32)
    for i in range(n):
        for j in range(n):
            lf[i, j, int(15 + d * u[i]), int(16 + d * u[j]), 0] = 1.0
    stack, _ = focal_stack(lf, alphas=[d, -d, 0.0], u=u, v=u)
    assert stack[0, 15, 16, 0] == pytest.approx(1.0)
    assert stack[1].max() < 0.1 and stack[2].max() < 0.1


def test_weights_normalise_and_zero_weight_gives_zero():
    lf, weight = _random_lf(3, 3, seed=2)
    u = view_offsets(3)
    # Scaling all weights leaves the stack unchanged.
    a, _ = focal_stack(lf, alphas=[0.4], u=u, v=u, weight=weight)
    b, _ = focal_stack(lf, alphas=[0.4], u=u, v=u, weight=weight * 0.25)
    assert np.max(np.abs(a - b)) < 1e-5
    # Zero weight on the left half of every view: no support there at α = 0.
    w = weight.copy()
    w[..., :10] = 0
    stack, wsum = focal_stack(lf, alphas=[0.0], u=u, v=u, weight=w)
    assert np.all(stack[0, :, :10] == 0) and np.all(wsum[0, :, :10] == 0)
    assert np.all(wsum[0, :, 10:] > 0)
    # A view with zero weight is ignored: same as dropping it.
    w = np.ones_like(weight)
    w[0, 0] = 0
    with_w, _ = focal_stack(lf, alphas=[0.7], u=u, v=u, weight=w)
    ref = _scipy_reference(lf, [0.7], u, u, w)
    assert np.max(np.abs(with_w - ref)) < 1e-5


def test_refocus_equals_stack_slice_and_alpha_zero_is_the_mean():
    lf, _ = _random_lf(3, 4, seed=3)
    u, v = view_offsets(3), view_offsets(4)
    stack, _ = focal_stack(lf, alphas=[0.0, 0.83], u=u, v=v)
    np.testing.assert_array_equal(refocus(lf, alpha=0.83, u=u, v=v), stack[1])
    np.testing.assert_allclose(stack[0], lf.mean(axis=(0, 1)), atol=1e-6)


@pytest.mark.parametrize("tile", [1, 4, 100])
def test_tile_size_does_not_change_the_result(tile):
    lf, weight = _random_lf(3, 3, seed=4)
    u = view_offsets(3)
    ref, _ = focal_stack(lf, alphas=[-1.3, 0.6], u=u, v=u, weight=weight)
    got, _ = focal_stack(lf, alphas=[-1.3, 0.6], u=u, v=u, weight=weight, tile_rows=tile)
    np.testing.assert_array_equal(got, ref)


def test_bad_inputs_raise_clear_errors():
    lf, weight = _random_lf(3, 3)
    u = view_offsets(3)
    with pytest.raises(ValueError, match="5-D"):
        focal_stack(lf[0], alphas=[0], u=u, v=u)
    with pytest.raises(ValueError, match="2 u and 3 v offsets"):
        focal_stack(lf, alphas=[0], u=u[:2], v=u)
    with pytest.raises(ValueError, match="weight shape"):
        focal_stack(lf, alphas=[0], u=u, v=u, weight=weight[..., :5])
    with pytest.raises(ValueError, match="alphas holds non-finite"):
        focal_stack(lf, alphas=[0, np.nan], u=u, v=u)
    assert count_nonfinite(lf) == 0
    lf[1, 2, 3, 4, 0] = np.nan
    lf[0, 0, 0, 0, 2] = np.inf
    assert count_nonfinite(lf) == 2


def test_focal_stack_stage_output_and_params():
    lf, weight = _random_lf(5, 5, seed=5)
    ds = make_light_field(lf, weight=weight, attrs={"camera": "test"})
    stage = FocalStack()
    ctx = StageContext(capture="cap", node="fs")
    out = stage.run({"lf": ds}, stage.Params(), ctx)
    grid = AlphaRange(**PAPER_ALPHA).values()
    assert len(grid) == 20
    assert out["focal_stack"].dims == ("alpha", "y", "x", "channel")
    assert out["weight_sum"].dims == ("alpha", "y", "x")
    np.testing.assert_allclose(out["alpha"].values, grid)
    assert list(out["channel"].values) == ["R", "G", "B"]
    assert out.attrs["camera"] == "test"
    ref, _ = focal_stack(lf, alphas=grid, u=ds["u"].values, v=ds["v"].values, weight=weight)
    np.testing.assert_array_equal(out["focal_stack"].values, ref)
    # A dict range and an explicit list both validate.
    p = stage.Params.model_validate({"alpha": {"start": -1, "stop": 1, "step": 0.5}})
    assert stage.run({"lf": ds}, p, ctx).sizes["alpha"] == 5
    p = stage.Params.model_validate({"alpha": [0.25, -0.5]})
    np.testing.assert_allclose(stage.run({"lf": ds}, p, ctx)["alpha"].values, [0.25, -0.5])
    with pytest.raises(ValueError):
        stage.Params.model_validate({"alpha": [0.1], "bogus": 1})


def test_focal_stack_stage_rejects_nan_samples():
    lf, _ = _random_lf(3, 3)
    lf[1, 1, 5, 5, 1] = np.nan
    stage = FocalStack()
    with pytest.raises(ValueError, match="input 'lf' of capture 'cap': 1 NaN/inf"):
        stage.run({"lf": make_light_field(lf)}, stage.Params(), StageContext(capture="cap", node="fs"))
