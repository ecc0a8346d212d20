"""The LFToolbox baselines against LFToolbox itself (outputs computed under GNU Octave).

The fixture ``tests/fixtures/lftoolbox/lftoolbox_octave.npz`` and how it was made are described
in that folder's README. LFToolbox computes in single precision (H and FFTs), so agreement is
to float32 rounding: H within 1e-6 absolute (H ≤ 1), outputs within 2e-6 relative to their range.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from lfgraph_plugins.baselines.filt4d import filt4d_fft
from lfgraph_plugins.baselines.freq_filters import (
    FilterDesign,
    HyperfanOptions,
    build_2d_fan,
    build_hypercone,
    build_hyperfan,
    build_plane,
)

FIXTURE = Path(__file__).resolve().parents[2] / "fixtures" / "lftoolbox" / "lftoolbox_octave.npz"
H_TOL = 1e-6
OUT_TOL = 2e-6


@pytest.fixture(scope="module")
def ref():
    with np.load(FIXTURE) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["spec"] = json.loads(str(arrays["spec"]))
    return arrays


def _build(kind, size, slopes, bw, options):
    """The response LFToolbox was asked for; the fixture names options as the stage's params do."""
    options = dict(options)
    method = {k: options.pop(k) for k in fields_of(HyperfanOptions) if k in options}
    design = FilterDesign(aspect=options.pop("aspect4d", 1.0), extent=options.pop("extent4d", 1.0), **options)
    if kind == "plane":
        return build_plane(size, *slopes, bw, design=design, **method)
    if kind == "hyperfan":
        return build_hyperfan(size, *slopes, bw, method=HyperfanOptions(**method), design=design)
    if kind == "hypercone":
        return build_hypercone(size, bw, design=design, **method)
    raise AssertionError(kind)


def fields_of(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _filtered_cases():
    return [(name, pad) for name in ("plane_gauss", "plane_butter", "hyperfan_gauss", "hyperfan_butter")
            for pad in ("nopad", "pad")]


def test_fixture_is_small_and_self_describing(ref):
    assert FIXTURE.stat().st_size + (FIXTURE.parent / "README.md").stat().st_size <= 1_000_000
    assert ref["input_lf"].shape == tuple(ref["spec"]["input"]["lf_shape"])
    assert set(ref["spec"]["filtered"]) == {c for c, _ in _filtered_cases()}


@pytest.mark.parametrize("name,pad", _filtered_cases())
def test_response_matches_lftoolbox(ref, name, pad):
    case = ref["spec"]["filtered"][name]
    size = ref["spec"]["pad_size"] if pad == "pad" else ref["input_lf"].shape[:4]
    expected = ref[f"H__{name}_{pad}"]
    got = _build(case["kind"], size, case["slopes"], case["bw"], case["options"]).full()
    assert got.shape == expected.shape and got.dtype == expected.dtype
    np.testing.assert_allclose(got, expected, rtol=0, atol=H_TOL)


@pytest.mark.parametrize("name,pad", _filtered_cases())
def test_filtered_light_field_matches_lftoolbox(ref, name, pad):
    case = ref["spec"]["filtered"][name]
    lf4 = ref["input_lf"]
    size = ref["spec"]["pad_size"] if pad == "pad" else lf4.shape[:4]
    h = _build(case["kind"], size, case["slopes"], case["bw"], case["options"])
    out, wout = filt4d_fft(lf4[..., :3], h, weight=lf4[..., 3])
    expected = ref[f"out__{name}_{pad}"]
    got = np.concatenate([out, wout[..., None]], axis=-1)
    scale = np.abs(expected).max()
    assert np.abs(got - expected).max() <= OUT_TOL * scale
    # the same pixels are zeroed / clamped
    np.testing.assert_array_equal(got == 0, expected == 0)


def test_missing_weight_appends_ones_like_lftoolbox(ref):
    lf4 = ref["input_lf"]
    h = build_plane(ref["spec"]["pad_size"], -0.35, 0.08)
    out, wout = filt4d_fft(lf4[..., :3], h)
    got = np.concatenate([out, wout[..., None]], axis=-1)
    expected = ref["out__plane_gauss_noweight_pad"]
    assert np.abs(got - expected).max() <= OUT_TOL * np.abs(expected).max()


def test_unnormalised_unclamped_filtering_matches_lftoolbox(ref):
    lf4 = ref["input_lf"]
    h = build_plane(ref["spec"]["pad_size"], -0.35, 0.08)
    out, wout = filt4d_fft(lf4[..., :3], h, weight=lf4[..., 3], normalize=False, clamp=False)
    got = np.concatenate([out, wout[..., None]], axis=-1)
    expected = ref["out__plane_gauss_raw_pad"]
    assert np.abs(got - expected).max() <= OUT_TOL * np.abs(expected).max()


@pytest.mark.parametrize("name", [
    "h_plane_rotate", "h_plane_extent_window", "h_plane_extent", "h_plane_aliased", "h_plane_aspect",
    "h_plane_double_butter2", "h_hyperfan_conebw_butter2", "h_hyperfan_conedirect", "h_hyperfan_sweep",
    "h_hyperfan_aliased", "h_hyperfan_extent_window_aspect", "h_hypercone", "h_plane_3db",
])
def test_filter_options_match_lftoolbox(ref, name):
    case = ref["spec"]["responses"][name]
    expected = ref[f"H__{name}"]
    got = _build(case["kind"], case["size"], case["slopes"], case["bw"], case["options"]).full()
    assert got.dtype == expected.dtype
    np.testing.assert_allclose(got, expected, rtol=0, atol=H_TOL)


def test_2d_fan_matches_lftoolbox_after_ordering_slopes(ref):
    case = ref["spec"]["responses"]["h_fan2d_swapped"]
    m_hi, m_lo = case["slopes"]  # LFToolbox was given them reversed and swapped them
    got = build_2d_fan(case["size"], m_lo, m_hi, case["bw"])
    np.testing.assert_allclose(got, ref["H__h_fan2d_swapped"], rtol=0, atol=H_TOL)
    with pytest.raises(ValueError, match="slope1 ≤ slope2"):
        build_2d_fan(case["size"], m_hi, m_lo, case["bw"])
