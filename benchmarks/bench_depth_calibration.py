"""Benchmark: depth calibration (α ↔ metric distance) on the synthetic camera, and distances of unseen targets.

    python benchmarks/bench_depth_calibration.py [--seed 3] [--size 200,280] [--path ideal|raw]

A board, a text label and a step edge on one plane at 20, 21, …, 40 cm (f_M 18.80 mm, focus 25 cm)
through the camera's ideal 15 × 15 light field (``--path ideal``; ``raw`` would render and decode
each, which the pipeline ``pipelines/depth-calibration.yaml`` does): α of the board by the
alpha-search kernel (Tenengrad maximum on the −2:0.21:2 grid + sub-step refinement) against the
closed-form α(z) of :mod:`lfgraph_plugins.synthetic_camera.optics`; the thin-lens fit
α(z) = a − b/(z − z0); then **unseen** targets (other textures, seeded by ``--seed``, at distances
between the sweep's) mapped back to mm. Printed: max |α − truth| over the sweep (target ≤ 0.05),
the distance errors (targets ≤ 5 mm at 20–30 cm, ≤ 10 mm at 30–40 cm), the refocusing intervals
and their number (the paper: six), and as the baseline measured in the same run the distance from
the grid argmax α alone (no refinement): its max error over ours.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

F, FX = 0.0188, 1085.43


def px(v, z):
    return v * (z - F) / FX


def sweep_scene(z):
    from lfgraph_plugins.synthetic_camera.params import Background, PlaneObject, SceneParams, TextureSpec

    return SceneParams(background=Background(distance_m=1.2), objects=[
        PlaneObject(name="board", distance_m=z, centre_m=(px(-70, z), 0.0),
                    texture=TextureSpec(kind="checkerboard", feature_m=px(150 / 10.5, z), contrast=0.9))])


def target_scene(z, seed):
    from lfgraph_plugins.synthetic_camera.params import Background, PlaneObject, SceneParams, TextureSpec

    kind = "text" if seed % 2 else "noise"
    return SceneParams(background=Background(distance_m=1.2), objects=[
        PlaneObject(name="target", distance_m=z, centre_m=(px(10, z), px(5, z)), size_m=(px(160, z), px(110, z)),
                    texture=TextureSpec(kind=kind, seed=seed))])


def measure(cam, scene, name):
    from lfgraph.model import view_offsets
    from lfgraph_plugins.alpha_search.search import search_alpha
    from lfgraph_plugins.synthetic_camera.ideal import ground_truth, ideal_light_field, ideal_weight

    truth = ground_truth(cam, scene)
    lf = ideal_light_field(cam, scene)
    n = lf.shape[0]
    res = search_alpha(lf, u=view_offsets(n), v=view_offsets(n), rois={name: truth["rois"][name]},
                       alphas=np.round(np.arange(-2, 2 + 1e-9, 0.21), 10), weight=ideal_weight(cam))
    return float(res.alpha_refined[0]), float(res.alpha_best[0]), float(truth["objects"][name]["alpha"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--size", default="200,280")
    args = ap.parse_args(argv)
    from lfgraph_plugins.calibration.depth import fit_alpha_distance, refocus_intervals
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets
    from lfgraph_plugins.synthetic_camera.params import CameraParams

    rows, cols = (int(v) for v in args.size.split(","))
    cam = camera_for_lenslets(rows, cols, CameraParams(noise=False))
    start = time.perf_counter()
    z = np.arange(200.0, 401.0, 10.0)
    meas = [measure(cam, sweep_scene(v / 1000), "board") for v in z]
    alpha, grid_alpha, truth = (np.array(c) for c in zip(*meas))
    model = fit_alpha_distance(z, alpha, names=[f"{v:g} mm" for v in z])
    base_model = fit_alpha_distance(z, grid_alpha + np.linspace(0, 1e-6, z.size))
    rng = np.random.default_rng(args.seed)
    unseen = np.sort(np.concatenate([rng.uniform(205, 295, 4), rng.uniform(305, 395, 4)]))
    rows_out = []
    for i, d in enumerate(unseen):
        a, ag, t = measure(cam, target_scene(d / 1000, args.seed * 10 + i), "target")
        rows_out.append((d, a, t, float(model.distance(a)), float(model.distance_std(np.array([a]))[0]),
                         float(base_model.distance(ag))))
    wall = time.perf_counter() - start
    err_alpha = np.abs(alpha - truth)
    print(f"depth calibration, sweep 200–400 mm every 10 mm, {cam.width}×{cam.height} sensor crop; wall {wall:.0f} s")
    print(f"  |α − truth| max {err_alpha.max():.4f} (target ≤ 0.05) at {z[int(np.argmax(err_alpha))]:g} mm; "
          f"{'pass' if err_alpha.max() <= 0.05 else 'FAIL'}")
    print(f"  model α(z) = {model.a:+.4f} − {model.b:.2f}/(z − {model.z0:.2f}); σ_α {model.sigma_alpha:.4f}")
    ok = True
    worst = {"near": 0.0, "far": 0.0}
    for d, a, t, zd, sd, zb in rows_out:
        lim = 5.0 if d <= 300 else 10.0
        e = zd - d
        ok &= abs(e) <= lim
        worst["near" if d <= 300 else "far"] = max(worst["near" if d <= 300 else "far"], abs(e))
        print(f"  unseen target at {d:6.1f} mm: α {a:+.4f} (truth {t:+.4f}) → {zd:6.1f} ± {sd:.1f} mm, error {e:+.2f} "
              f"(≤ {lim:g}) {'pass' if abs(e) <= lim else 'FAIL'}; grid-argmax baseline {zb - d:+.1f} mm")
    base_worst = max(abs(zb - d) for d, *_, zb in rows_out)
    print(f"  worst distance error: {worst['near']:.2f} mm (20–30 cm), {worst['far']:.2f} mm (30–40 cm); baseline "
          f"(grid argmax α) {base_worst:.1f} mm: ratio baseline / ours = {base_worst / max(worst.values()):.1f}")
    iv = refocus_intervals(model)
    print(f"  {len(iv)} depth images in 200–400 mm on the 0.21 grid (the paper: 6): "
          + ", ".join(f"α {i['alpha']:+.2f}: {i['z_from_mm']:.0f}–{i['z_to_mm']:.0f}" for i in iv))
    return 0 if ok and err_alpha.max() <= 0.05 else 1


if __name__ == "__main__":
    sys.exit(main())
