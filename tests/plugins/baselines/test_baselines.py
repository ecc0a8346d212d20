"""Tests of the LFToolbox baselines: filter properties, the float64 reference, α ↔ slope, stages.

Agreement with LFToolbox itself (run under Octave) is in ``test_baselines_octave.py``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lfgraph import StageContext
from lfgraph.model import centre_view_index, make_light_field
from lfgraph_plugins.baselines.alpha import alpha_from_slope, lftoolbox_shiftsum_slope_from_alpha, slope_from_alpha
from lfgraph_plugins.baselines.filt4d import MIN_WEIGHT, filt4d_fft, filt4d_reference
from lfgraph_plugins.baselines.freq_filters import FilterDesign, FreqFilter, HyperfanOptions, build_hyperfan, build_plane
from lfgraph_plugins.baselines.stage import (
    HyperfanFilter,
    HyperfanFilterParams,
    PlanarFilter,
    PlanarFilterParams,
)
from lfgraph_plugins.quality.metrics import tenengrad

SIZES = [(5, 4, 12, 15), (4, 5, 9, 8), (3, 3, 8, 8)]


def _reflect(h, dims):
    idx = [np.arange(n) if d not in dims else (-np.arange(n)) % n for d, n in enumerate(h.shape)]
    return h[np.ix_(*idx)]


def _random_lf(shape, nc=3, seed=0):
    rng = np.random.default_rng(seed)
    lf = rng.random(shape + (nc,), dtype=np.float32)
    weight = (0.3 + 0.7 * rng.random(shape)).astype(np.float32)
    return lf, weight


# --- responses --------------------------------------------------------------------------------


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("kind", ["plane", "hyperfan"])
def test_response_is_symmetrised_and_bounded(size, kind):
    h = (build_plane(size, -0.4, 0.1) if kind == "plane" else build_hyperfan(size, -0.4, 0.6, 0.1)).full()
    assert h.dtype == np.float32 and h.shape == size
    for dims in ((0, 1, 2, 3), (1, 3), (0, 2)):  # LFToolbox's three symmetrising reflections
        np.testing.assert_array_equal(h, _reflect(h, dims))
    assert h.min() >= 0 and h.max() <= 1 and h[0, 0, 0, 0] == 1  # DC passes


@pytest.mark.parametrize("rolloff", ["gaussian", "butter"])
def test_response_is_one_over_root2_at_distance_bw(rolloff):
    bw = 0.125  # = 2/16: the grid point ω_u = 2/16 (index 2) is at distance BW
    plane = build_plane((16, 16, 8, 8), 0.0, bw, design=FilterDesign(rolloff=rolloff)).full()
    assert plane[2, 0, 0, 0] == pytest.approx(1 / math.sqrt(2), abs=1e-7)
    assert plane[0, 2, 0, 0] == pytest.approx(1 / math.sqrt(2), abs=1e-7)
    # a sloped plane: distance (ω_u + m ω_y)² + (ω_v + m ω_x)², here ω_y = 0 at index 0
    sloped = build_plane((16, 16, 8, 8), 0.7, bw, design=FilterDesign(rolloff=rolloff)).full()
    assert sloped[2, 0, 0, 0] == pytest.approx(1 / math.sqrt(2), abs=1e-7)
    # hyperfan with m1 = m2 = 0 at ω = (2/16, 0, 0, 0): on the hypercone, fan distance ω_u² = BW²
    fan = build_hyperfan((16, 16, 8, 8), 0.0, 0.0, bw, design=FilterDesign(rolloff=rolloff)).full()
    assert fan[2, 0, 0, 0] == pytest.approx(1 / math.sqrt(2), abs=1e-7)


def test_butter_order_sharpens_the_transition():
    h2 = build_plane((16, 16, 8, 8), 0.0, 0.125, design=FilterDesign(rolloff="butter", order=2)).full()
    h8 = build_plane((16, 16, 8, 8), 0.0, 0.125, design=FilterDesign(rolloff="butter", order=8)).full()
    assert h8[1, 0, 0, 0] > h2[1, 0, 0, 0] and h8[3, 0, 0, 0] < h2[3, 0, 0, 0]  # inside / outside BW


def test_full_and_half_agree():
    f = build_hyperfan((5, 4, 12, 15), -0.2, 0.5, 0.08)
    g = FreqFilter.from_full(f.full())
    np.testing.assert_array_equal(g.half, f.half)
    # a non-symmetric response is reduced to the part real filtering sees
    rng = np.random.default_rng(3)
    h = rng.random((3, 4, 5, 6))
    np.testing.assert_allclose(FreqFilter.from_full(h).full(), (h + _reflect(h, (0, 1, 2, 3))) / 2)


# --- applying ---------------------------------------------------------------------------------


@pytest.mark.parametrize("shape,size", [((5, 4, 12, 15), (5, 4, 12, 15)), ((5, 4, 12, 15), (6, 7, 16, 18)),
                                        ((4, 5, 9, 8), (4, 5, 9, 8))])
@pytest.mark.parametrize("with_weight", [False, True])
def test_float32_filter_matches_complex128_reference(shape, size, with_weight):
    lf, weight = _random_lf(shape)
    w = weight if with_weight else None
    butter = FilterDesign(rolloff="butter")
    for h in (build_plane(size, -0.3, 0.1), build_hyperfan(size, -0.3, 0.5, 0.1, design=butter)):
        out, wout = filt4d_fft(lf, h, weight=w)
        ref, wref = filt4d_reference(lf, h.full(), weight=w)
        assert out.dtype == np.float32 and out.shape == lf.shape and wout.shape == shape
        assert np.abs(out - ref).max() < 2e-6 and np.abs(wout - wref).max() < 2e-6
        raw, _ = filt4d_fft(lf, h, weight=w, normalize=False, clamp=False)
        rref, _ = filt4d_reference(lf, h.full(), weight=w, normalize=False, clamp=False)
        assert np.abs(raw - rref).max() < 2e-6


def test_symmetric_response_gives_a_real_result():
    lf, _ = _random_lf((4, 5, 9, 8), nc=1)
    h = build_hyperfan((4, 5, 9, 8), -0.3, 0.5, 0.1).full().astype(np.float64)
    y = np.fft.ifftn(np.fft.fftn(lf[..., 0]) * h)
    assert np.abs(y.imag).max() < 1e-12 * np.abs(y.real).max()


def test_output_is_weight_normalised():
    # a constant colour stays constant whatever the weight: filt(c·w) / filt(w) = c
    _, weight = _random_lf((5, 4, 12, 15))
    colour = np.array([0.2, 0.5, 0.9], dtype=np.float32)
    lf = np.broadcast_to(colour, (5, 4, 12, 15, 3)).copy()
    for pad in ((5, 4, 12, 15), (6, 6, 16, 20)):
        out, wout = filt4d_fft(lf, build_plane(pad, 0.4, 0.05), weight=weight)
        valid = wout > 0.05
        assert valid.mean() > 0.9
        np.testing.assert_allclose(out[valid], np.broadcast_to(colour, out.shape)[valid], atol=2e-5)


def test_min_weight_zeroes_and_clamp_limits():
    lf, weight = _random_lf((4, 5, 9, 8))
    weight[1] = 0.0
    h = build_plane((4, 5, 9, 8), 0.0, 5.0)  # wide passband ≈ all-pass: row 1 stays ~0
    out, wout = filt4d_fft(lf, h, weight=weight, min_weight=1e-3)
    ref, wref = filt4d_reference(lf, h.full(), weight=weight, min_weight=1e-3)
    zero = wref == 0
    assert zero.any()
    np.testing.assert_array_equal(wout == 0, zero)
    assert np.all(out[zero] == 0)
    assert out.min() >= 0 and out.max() <= 1 and wout.max() <= 1
    out_all, w_all = filt4d_fft(lf, h, weight=weight, min_weight=10.0)
    assert not out_all.any() and not w_all.any()
    raw, _ = filt4d_fft(lf * 3 - 1, h, weight=weight, clamp=False)
    assert raw.min() < 0 and raw.max() > 1
    assert MIN_WEIGHT == pytest.approx(1.1920929e-06)


def test_dc_shortcut_for_missing_weight_equals_filtering_ones():
    lf, _ = _random_lf((5, 4, 12, 15))
    h = build_hyperfan((5, 4, 12, 15), -0.3, 0.5, 0.1)
    out, wout = filt4d_fft(lf, h)
    out1, wout1 = filt4d_fft(lf, h, weight=np.ones((5, 4, 12, 15), np.float32))
    assert np.abs(out - out1).max() < 1e-6 and np.abs(wout - wout1).max() < 1e-6


def test_constant_weight_shortcut_equals_filtering_the_weight():
    # a constant weight is not transformed (its filtered value is c·H(0)): same as filtering it
    lf, _ = _random_lf((5, 4, 12, 15))
    weight = np.full((5, 4, 12, 15), 0.7, np.float32)
    h = build_hyperfan((5, 4, 12, 15), -0.3, 0.5, 0.1)
    out, wout = filt4d_fft(lf, h, weight=weight)
    ref, wref = filt4d_reference(lf, h.full(), weight=weight)
    assert np.abs(out - ref).max() < 2e-6 and np.abs(wout - wref).max() < 2e-6
    raw, wraw = filt4d_fft(lf, h, weight=weight, normalize=False, clamp=False)
    rref, wrref = filt4d_reference(lf, h.full(), weight=weight, normalize=False, clamp=False)
    assert np.abs(raw - rref).max() < 2e-6 and np.abs(wraw - wrref).max() < 2e-6


def test_result_does_not_depend_on_the_thread_count():
    lf, weight = _random_lf((5, 4, 12, 15))
    h = build_plane((6, 7, 16, 18), -0.3, 0.1)  # padded: every piece of the transform runs
    one = filt4d_fft(lf, h, weight=weight, workers=1)
    for workers in (2, 3):
        many = filt4d_fft(lf, h, weight=weight, workers=workers)
        assert np.array_equal(one[0], many[0]) and np.array_equal(one[1], many[1])


# --- bad input --------------------------------------------------------------------------------


def test_bad_filter_parameters_raise():
    with pytest.raises(ValueError, match="BW must be a finite number > 0"):
        build_plane((4, 4, 8, 8), 0.0, 0.0)
    with pytest.raises(ValueError, match="BW must be a finite number > 0"):
        build_hyperfan((4, 4, 8, 8), 0.0, 1.0, -0.1)
    with pytest.raises(ValueError, match=r"slope1 ≤ slope2.*1 > 0.*swap them silently"):
        build_hyperfan((4, 4, 8, 8), 1.0, 0.0, 0.1)
    with pytest.raises(ValueError, match="unknown rolloff"):
        build_plane((4, 4, 8, 8), 0.0, 0.1, design=FilterDesign(rolloff="sinc"))
    with pytest.raises(ValueError, match="4 positive integers"):
        build_plane((4, 8, 8), 0.0, 0.1)
    with pytest.raises(ValueError, match="slope must be a finite number"):
        build_plane((4, 4, 8, 8), float("nan"), 0.1)
    with pytest.raises(ValueError, match="order must be a finite number > 0"):
        build_plane((4, 4, 8, 8), 0.0, 0.1, design=FilterDesign(rolloff="butter", order=0))


def test_bad_light_field_raises():
    lf, weight = _random_lf((4, 5, 9, 8))
    h = build_plane((4, 5, 9, 8), 0.0, 0.1)
    with pytest.raises(ValueError, match="must be 5-D"):
        filt4d_fft(lf[..., 0], h)
    with pytest.raises(ValueError, match="weight shape"):
        filt4d_fft(lf, h, weight=weight[:, :, :4])
    with pytest.raises(ValueError, match="smaller than the light field"):
        filt4d_fft(lf, build_plane((4, 5, 8, 8), 0.0, 0.1))
    lf[1, 2, 3, 4, 0] = np.nan
    with pytest.raises(ValueError, match="light field holds 1 non-finite"):
        filt4d_fft(lf, h)
    weight[0, 0, 0, 0] = np.inf
    with pytest.raises(ValueError, match="weight holds 1 non-finite"):
        filt4d_fft(np.nan_to_num(lf), h, weight=weight)


# --- α ↔ slope --------------------------------------------------------------------------------


def test_alpha_slope_mapping():
    assert slope_from_alpha(0.37) == 0.37 and alpha_from_slope(-1.2) == -1.2
    assert slope_from_alpha(0.8, aspect4d=(1, 1, 2, 2)) == pytest.approx(0.4)
    assert alpha_from_slope(slope_from_alpha(0.8, aspect4d=(2, 2, 3, 3)), aspect4d=(2, 2, 3, 3)) == pytest.approx(0.8)
    with pytest.raises(ValueError, match="different slopes"):
        slope_from_alpha(1.0, aspect4d=(1, 1, 2, 3))


def test_passband_lies_on_the_predicted_plane():
    # ω_u + m ω_y = 0 and ω_v + m ω_x = 0, with m = slope_from_alpha(α): for α = 1 on a square grid
    # H = 1 exactly where ω_u = −ω_y and ω_v = −ω_x
    h = build_plane((8, 8, 8, 8), slope_from_alpha(1.0), 0.05).full()
    f = np.fft.fftfreq(8)
    fu, fv, fy, fx = np.meshgrid(f, f, f, f, indexing="ij")
    on = (fu + fy == 0) & (fv + fx == 0)
    assert on.sum() == 7 * 7 and np.all(h[on] == 1) and h[~on].max() < 0.5


def _plane_scene(alpha0, n=9, size=32, seed=5):
    """Periodic band-limited texture seen at disparity alpha0 (exact Fourier shifts), 1 channel."""
    rng = np.random.default_rng(seed)
    spec = np.fft.fft2(rng.random((size, size)))
    fy, fx = np.meshgrid(np.fft.fftfreq(size), np.fft.fftfreq(size), indexing="ij")
    spec *= np.exp(-((fy**2 + fx**2) / (2 * 0.18**2)))
    offs = np.arange(n) - (n - 1) / 2
    lf = np.empty((n, n, size, size, 1), np.float32)
    for i, u in enumerate(offs):
        for j, v in enumerate(offs):  # view(u, v) = I(y − α0 u, x − α0 v)
            lf[i, j, :, :, 0] = np.fft.ifft2(spec * np.exp(-2j * np.pi * (fy * alpha0 * u + fx * alpha0 * v))).real
    lf = (lf - lf.min()) / (lf.max() - lf.min())
    return lf, np.fft.ifft2(spec).real


def test_planar_filter_focuses_at_alpha_of_the_plane():
    alpha0 = 0.6
    lf, truth = _plane_scene(alpha0)
    c = centre_view_index(lf.shape[0])
    alphas = alpha0 + np.array([-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0])
    sharp, corr = [], []
    for a in alphas:
        out, _ = filt4d_fft(lf, build_plane(lf.shape[:4], slope_from_alpha(a), 0.08))
        img = out[c, c, :, :, 0]
        sharp.append(tenengrad(img))
        corr.append(np.corrcoef(img.ravel(), truth.ravel())[0, 1])
    best = int(np.argmax(sharp))
    assert alphas[best] == pytest.approx(alpha0)
    assert sharp[best] > 3 * max(sharp[0], sharp[-1])
    assert corr[best] > 0.999 and max(corr[0], corr[-1]) < 0.8  # in focus: the texture itself
    # the hyperfan keeps the plane only when α0 lies in [α1, α2]
    inside, _ = filt4d_fft(lf, build_hyperfan(lf.shape[:4], slope_from_alpha(alpha0 - 0.3),
                                              slope_from_alpha(alpha0 + 0.3), 0.08))
    outside, _ = filt4d_fft(lf, build_hyperfan(lf.shape[:4], slope_from_alpha(alpha0 + 0.7),
                                               slope_from_alpha(alpha0 + 1.3), 0.08))
    assert tenengrad(inside[c, c, :, :, 0]) > 3 * tenengrad(outside[c, c, :, :, 0])


def _shift_mean(lf, alpha):
    """lfgraph's refocus by definition (lfgraph.model): mean over views of view(u, v) sampled at
    (y + α u, x + α v); bilinear, periodic (the synthetic scene is periodic)."""
    import scipy.ndimage as ndi

    offs = np.arange(lf.shape[0]) - (lf.shape[0] - 1) / 2
    acc = np.zeros(lf.shape[2:4])
    for i, u in enumerate(offs):
        for j, v in enumerate(offs):  # out(y, x) = view(y + αu, x + αv)  ⇔  shift by −α(u, v)
            acc += ndi.shift(lf[i, j, :, :, 0].astype(np.float64), (-alpha * u, -alpha * v), order=1, mode="grid-wrap")
    return acc / lf.shape[0] ** 2


def test_planar_hyperfan_and_shift_sum_focus_at_the_same_alpha():
    alpha0 = -1.2
    lf, _ = _plane_scene(alpha0)
    alphas = alpha0 + np.linspace(-0.3, 0.3, 7)  # steps of 0.1: finer than the 9/8 shift-sum factor

    def planar(slope):
        return tenengrad(filt4d_fft(lf, build_plane(lf.shape[:4], slope, 0.04))[0][4, 4])

    ss = [tenengrad(_shift_mean(lf, a)) for a in alphas]
    pl = [planar(slope_from_alpha(a)) for a in alphas]
    hf = [tenengrad(filt4d_fft(lf, build_hyperfan(lf.shape[:4], slope_from_alpha(a - 0.05),
                                                  slope_from_alpha(a + 0.05), 0.04))[0][4, 4]) for a in alphas]
    assert int(np.argmax(ss)) == int(np.argmax(pl)) == int(np.argmax(hf)) == 3
    # LFFiltShiftSum's slope convention (α·(N−1)/N) would focus the planar filter elsewhere
    wrong = [planar(lftoolbox_shiftsum_slope_from_alpha(a, 9)) for a in alphas]
    assert int(np.argmax(wrong)) != 3


def test_planar_filter_and_lfgraph_focal_stack_agree_on_alpha():
    from lfgraph_plugins.refocus import shift_sum
    alpha0 = 0.35
    lf, _ = _plane_scene(alpha0)
    offs = np.arange(9) - 4.0
    alphas = alpha0 + np.linspace(-0.6, 0.6, 7)
    stack, _ = shift_sum.focal_stack(lf, alphas=alphas, u=offs, v=offs)
    inner = (slice(6, -6), slice(6, -6))
    ss = [tenengrad(stack[k][inner]) for k in range(len(alphas))]
    pl = [tenengrad(filt4d_fft(lf, build_plane(lf.shape[:4], slope_from_alpha(a), 0.04))[0][4, 4][inner])
          for a in alphas]
    assert int(np.argmax(ss)) == int(np.argmax(pl)) == 3


def test_planar_stage_focuses_each_synthetic_object_at_its_ground_truth_alpha():
    from lfgraph_plugins.synthetic_scene.stage import SyntheticScene, SyntheticSceneParams

    ctx = StageContext(capture="synth", node="source")
    params = SyntheticSceneParams(views=7, size=(160, 240))
    scene = SyntheticScene().run({}, params, ctx)
    stated = {o.name: o.alpha for o in params.objects}  # the α each object is rendered at (its params)
    names = sorted(stated)
    alphas = [stated[n] for n in names]
    images = [PlanarFilter().run({"lf": scene}, PlanarFilterParams(alpha=a, bw=0.06), ctx)["image"].values
              for a in alphas]
    for k, name in enumerate(names):
        y0, y1, x0, x1 = scene.attrs["rois"][name]
        sharp = [tenengrad(img[y0:y1, x0:x1]) for img in images]
        assert int(np.argmax(sharp)) == k, (name, alphas, sharp)
        assert sharp[k] > 5 * max(v for i, v in enumerate(sharp) if i != k)


# --- stages -----------------------------------------------------------------------------------


def _dataset(shape=(5, 4, 12, 15), weight=True):
    lf, w = _random_lf(shape)
    return make_light_field(lf, weight=w if weight else None, attrs={"camera": "test"})


def test_planar_stage_outputs_filtered_lf_weight_and_centre_view():
    ds = _dataset()
    params = PlanarFilterParams(alpha=0.3, bw=0.06, pad_to=(6, 5, 14, 16))
    out = PlanarFilter().run({"lf": ds}, params, StageContext(capture="c", node="n"))
    lf_ref, w_ref = filt4d_fft(ds["lf"].values, build_plane((6, 5, 14, 16), 0.3, 0.06), weight=ds["weight"].values)
    np.testing.assert_array_equal(out["lf"].values, lf_ref)
    np.testing.assert_array_equal(out["weight"].values, w_ref)
    assert out["image"].dims == ("y", "x", "channel")
    np.testing.assert_array_equal(out["image"].values, lf_ref[2, 1])  # LFDisp: round(N/2), 1-based
    assert list(out["channel"].values) == ["R", "G", "B"] and list(out["u"].values) == list(ds["u"].values)
    info = out.attrs["baseline"]
    json.dumps(out.attrs)
    assert info["slope"] == 0.3 and info["alpha"] == 0.3 and info["filter_size"] == [6, 5, 14, 16]
    assert out.attrs["camera"] == "test"


def test_hyperfan_stage_without_weight():
    ds = _dataset(weight=False)
    params = HyperfanFilterParams(alpha1=-0.2, alpha2=0.5, bw=0.06, rolloff="butter")
    out = HyperfanFilter().run({"lf": ds}, params, StageContext(capture="c", node="n"))
    h = build_hyperfan((5, 4, 12, 15), -0.2, 0.5, 0.06, design=FilterDesign(rolloff="butter"))
    ref, wref = filt4d_fft(ds["lf"].values, h)
    np.testing.assert_array_equal(out["lf"].values, ref)
    np.testing.assert_array_equal(out["weight"].values, wref)
    assert out.attrs["baseline"]["slopes"] == [-0.2, 0.5]


def test_stage_params_reject_bad_values():
    with pytest.raises(ValueError, match="bw must be a finite bandwidth > 0"):
        PlanarFilterParams(alpha=0.0, bw=0.0)
    with pytest.raises(ValueError, match="bw must be a finite bandwidth > 0"):
        HyperfanFilterParams(alpha1=0.0, alpha2=1.0, bw=-1.0)
    with pytest.raises(ValueError, match="exactly one of alpha"):
        PlanarFilterParams(alpha=0.1, slope=0.1, bw=0.1)
    with pytest.raises(ValueError, match=r"alpha1 \(1.0\) > alpha2 \(0.0\)"):
        HyperfanFilterParams(alpha1=1.0, alpha2=0.0, bw=0.1)
    with pytest.raises(ValueError, match=r"slope1 \(0.5\) > slope2 \(-0.5\)"):
        HyperfanFilterParams(slope1=0.5, slope2=-0.5, bw=0.1)
    with pytest.raises(ValueError, match="either alpha1 and alpha2"):
        HyperfanFilterParams(alpha1=0.0, slope2=1.0, bw=0.1)
    with pytest.raises(ValueError, match="Extra inputs are not permitted"):
        PlanarFilterParams(alpha=0.0, bw=0.1, bandwidth=0.1)


def test_stage_rejects_bad_light_fields():
    ctx = StageContext(capture="c", node="n")
    params = PlanarFilterParams(alpha=0.0, bw=0.1)
    with pytest.raises(ValueError, match=r"at least 2×2 views, got 1×4"):
        PlanarFilter().run({"lf": _dataset((1, 4, 12, 15))}, params, ctx)
    ds = _dataset()
    with pytest.raises(ValueError, match="has dims"):
        PlanarFilter().run({"lf": ds.transpose("v", "u", "y", "x", "channel")}, params, ctx)
    ds["lf"].values[0, 0, 0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"variable 'lf' holds 1 NaN/inf"):
        PlanarFilter().run({"lf": ds}, params, ctx)
    with pytest.raises(ValueError, match="smaller than the light field"):
        PlanarFilter().run({"lf": _dataset()}, PlanarFilterParams(alpha=0.0, bw=0.1, pad_to=(5, 4, 10, 15)), ctx)


def test_flat_option_keywords_still_work_with_a_deprecation_warning():
    design = FilterDesign(rolloff="butter", order=2, aspect=(1, 1, 2, 2))
    with pytest.warns(DeprecationWarning, match="build_plane.*design=FilterDesign"):
        old = build_plane((4, 5, 9, 8), 0.3, 0.1, rolloff="butter", order=2, aspect4d=(1, 1, 2, 2))
    np.testing.assert_array_equal(old.half, build_plane((4, 5, 9, 8), 0.3, 0.1, design=design).half)
    with pytest.warns(DeprecationWarning, match="build_hyperfan"):
        old = build_hyperfan((4, 5, 9, 8), -0.3, 0.5, 0.1, hyperfan_method="sweep", sweep_steps=3, rolloff="butter")
    new = build_hyperfan((4, 5, 9, 8), -0.3, 0.5, 0.1, method=HyperfanOptions(hyperfan_method="sweep", sweep_steps=3),
                         design=FilterDesign(rolloff="butter"))
    np.testing.assert_array_equal(old.half, new.half)
    with pytest.raises(TypeError, match="unexpected keyword argument.*bogus"):
        build_plane((4, 4, 8, 8), 0.0, 0.1, bogus=1)
