"""Benchmark: does vignetting-correction's dehaze bring decoded views closer to the un-vignetted truth?

    python benchmarks/bench_dehaze.py [--size 120,170] [--seed 3]

A synthetic Illum capture (the camera's default scene on a reduced sensor, sensor noise on) is
decoded with its true lenslet grid twice: without the white-image division (the views keep the
micro-images' fall-off: the vignetting the paper's §2.2 step corrects) and with it. Each decode
goes through ``vignetting-correction`` (13 × 13 views kept) three ways: not at all, gain matching
alone (``dehaze: false``, the default), and the paper's dark-channel dehaze then gain (``dehaze:
true``, ω 0.95). The truth is the camera's ideal light field on the same grid (no vignetting, no
noise). Printed per way: the relative RMS error ``‖view − truth‖ / ‖truth‖`` over the inner pixels
(weight > 0, 4 px from the border), median and worst over the views the stage found dim
(mean < 0.9 × the centre view's), and the ratio against gain matching measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def errors(lf: np.ndarray, truth: np.ndarray, weight: np.ndarray, margin: int = 4) -> np.ndarray:
    """Per view ``(u, v)``: relative RMS error against ``truth`` over weight > 0.5, away from the border."""
    win = (slice(None), slice(None), slice(margin, -margin), slice(margin, -margin))
    a, t, w = lf[win].astype(np.float64), truth[win].astype(np.float64), weight[win] > 0
    num = (((a - t) ** 2) * w[..., None]).sum(axis=(2, 3, 4))
    den = ((t ** 2) * w[..., None]).sum(axis=(2, 3, 4))
    return np.sqrt(num / np.maximum(den, 1e-12))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="120,170", help="lenslet rows,cols of the sensor crop")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    import xarray as xr

    from lfgraph.model import make_light_field
    from lfgraph.plugins.stage import StageContext
    from lfgraph_plugins.aberration.stage import VignettingCorrection
    from lfgraph_plugins.decode.stage import LensletDecode
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro
    from lfgraph_plugins.views.select import select_views

    size = tuple(int(v) for v in args.size.split(","))
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        reader = SyntheticLytro()
        ctx = StageContext(capture="synthetic", node="source", artifact_dir=Path(tmp) / "capture")
        raw = reader.run({}, reader.Params(size=size, seed=args.seed), ctx)
        grid = xr.Dataset(attrs={"lenslet_grid": raw.attrs["ground_truth"]["optics"]["lenslet_grid"]})
        ideal = np.load(raw.attrs["synthetic_files"]["ideal_lf"])
        truth_ds = select_views(make_light_field(ideal), u=(-6, 6), v=(-6, 6))
        truth = truth_ds["lf"].values
        stage = VignettingCorrection()
        print(f"synthetic Illum capture {size[0]}×{size[1]} lenslets (seed {args.seed}); truth: the camera's ideal "
              f"light field; relative RMS error over the views found dim (13 × 13 kept)")
        for devignette in (False, True):
            dec = LensletDecode().run({"raw": raw, "grid": grid},
                                      LensletDecode.Params(contact_sheet=False, devignette=devignette), ctx)
            kept = select_views(dec, u=(-6, 6), v=(-6, 6))
            weight = kept["weight"].values
            # without the white image the views also carry the sensor's channel response and exposure: one
            # scale per channel, from the centre view (the stage's reference, never corrected), puts them on
            # the truth; what differs then is the views' fall-off
            c = kept["lf"].values.shape[0] // 2
            w0 = weight[c, c] > 0
            scale = kept["lf"].values[c, c][w0].mean(axis=0) / truth[c, c][w0].mean(axis=0)
            ref = truth * scale.astype(np.float32)
            ways = {"uncorrected": kept["lf"].values}
            for name, dehaze in (("gain only (default)", False), ("paper's dehaze ω 0.95", True)):
                out = stage.run({"lf": dec}, stage.Params(dehaze=dehaze), StageContext(capture="c", node="v"))
                ways[name] = out["lf"].values
                dim = out["mean_ratio_before"].values < stage.Params().threshold
            dim &= weight.max(axis=(2, 3)) > 0  # views the aperture mask zeroes are not dim, they are empty
            print(f"  decode {'÷ white image' if devignette else 'without the white image'}: {int(dim.sum())} of "
                  f"{dim.size} views dim (channel scale {np.round(scale, 3).tolist()} from the centre view)")
            if not dim.any():
                continue
            base = np.median(errors(ways["gain only (default)"], ref, weight)[dim])
            for name, lf in ways.items():
                e = errors(lf, ref, weight)[dim]
                print(f"    {name:24s} median {np.median(e):.4f}  worst {e.max():.4f}  ×{np.median(e) / base:.2f} "
                      "vs gain only")
    print(f"wall {time.perf_counter() - start:.0f} s; load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
