"""Decode fidelity: synthetic Illum raw (LFR container) → decoded light field vs the camera's
ideal light field, PSNR over the inner 13×13 views away from the image border."""

import numpy as np
import pytest
import xarray as xr

from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.decode.stage import LensletDecode
from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro


@pytest.mark.parametrize("noise", [False, True])
def test_decoded_synthetic_capture_matches_the_ideal_light_field(tmp_path, noise):
    reader = SyntheticLytro()
    ctx = StageContext(capture="synthetic", node="source", artifact_dir=tmp_path / "capture")
    raw = reader.run({}, reader.Params(size=(60, 90), camera={"noise": noise}), ctx)
    grid = xr.Dataset(attrs={"lenslet_grid": raw.attrs["ground_truth"]["optics"]["lenslet_grid"]})
    out = LensletDecode().run({"raw": raw, "grid": grid}, LensletDecode.Params(contact_sheet=False), ctx)
    ideal = np.load(raw.attrs["synthetic_files"]["ideal_lf"])
    lf = out["lf"].values
    assert lf.shape == ideal.shape and lf.shape[:2] == (15, 15)
    inner = (slice(1, 14), slice(1, 14))  # the 13×13 views the paper keeps
    margin = 4  # pixels away from the image border
    window = inner + (slice(margin, -margin), slice(margin, -margin))
    w = out["weight"].values[window]
    err = (lf[window] - ideal[window])[w > 0.5]
    # PSNR's MAX_I is the largest possible value: the light field's nominal range is [0, 1]
    psnr = 10 * np.log10(1.0 / np.mean(err.astype(np.float64) ** 2))
    print(f"decode fidelity (noise={noise}): PSNR {psnr:.2f} dB over {int((w > 0.5).sum() / 3)} view pixels")
    assert psnr >= 30
