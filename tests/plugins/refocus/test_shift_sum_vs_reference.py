"""The focal-stack kernel against the independent bilinear refocus of ``shift_sum_reference.py``
(explicit four-tap sums in float64, one view at a time), whatever the tiling and thread count."""

from __future__ import annotations

import numpy as np
import pytest

from lfgraph.model import view_offsets
from lfgraph_plugins.refocus.shift_sum import focal_stack

from shift_sum_reference import shift_sum  # tests/: on sys.path through its conftest.py

#: α of the paper's grid ends, the centre and fractional steps (every view shifts by a non-integer).
ALPHAS = np.array([-2.0, -1.37, -0.21, 0.0, 0.5, 1.13, 1.99])
PAD = 14  # ≥ max|α|·max|view offset| + 1: the reference's ROI never samples a border


@pytest.fixture(scope="module")
def light_field():
    rng = np.random.default_rng(7)
    u, v = view_offsets(9), view_offsets(7)
    ny, nx = 23 + 2 * PAD, 31 + 2 * PAD
    grey = rng.random((u.size, v.size, ny, nx)).astype(np.float32)
    return grey, u, v


@pytest.mark.parametrize("tile_rows", [1, 5, 16, 64])
def test_stack_equals_the_independent_refocus(light_field, tile_rows):
    grey, u, v = light_field
    stack, wsum = focal_stack(grey[..., None], alphas=ALPHAS, u=u, v=v, tile_rows=tile_rows)
    roi = [0, grey.shape[2] - 2 * PAD, 0, grey.shape[3] - 2 * PAD]
    for k, a in enumerate(ALPHAS):
        want = shift_sum(grey.astype(np.float64), u, v, float(a), roi, pad=PAD)
        got = stack[k, PAD:-PAD, PAD:-PAD, 0]
        np.testing.assert_allclose(got, want, atol=2e-6, err_msg=f"α = {a}")
    assert np.all(wsum == u.size * v.size)


def test_result_independent_of_threads_and_tiles(light_field, monkeypatch):
    """Tiles go to whichever thread is free: the split must not change a single bit."""
    import lfgraph_plugins.refocus.shift_sum as ss

    grey, u, v = light_field
    lf = np.repeat(grey[..., None], 3, axis=-1) * np.array([1.0, 0.5, 0.25], np.float32)
    base, _ = focal_stack(lf, alphas=ALPHAS, u=u, v=v, tile_rows=3)
    monkeypatch.setattr(ss, "kernel_threads", lambda: 1)
    serial, _ = focal_stack(lf, alphas=ALPHAS, u=u, v=v, tile_rows=3)
    assert np.array_equal(base, serial)
