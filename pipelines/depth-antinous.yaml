# Per-pixel α (depth) map of the real HCI 4D 'antinous' scene: focal stack over the scene's
# range, then the depth-map stage (angular variance + defocus, SGM, weighted median). Compare
# alpha_map with the ground truth gt_alpha of the source store (benchmarks/bench_depth_map.py
# prints BadPix0.07 and MSE×100 against plain depth from focus).
catalog: ../data-catalog.yaml
captures: [hci-antinous]
workdir: ../work/depth-antinous
stages:
  stack:
    plugin: focal-stack
    inputs: {lf: source}
    params: {alpha: {start: -3.2, stop: 3.4, step: 0.1}}
  depth:
    plugin: depth-map
    inputs: {lf: source, stack: stack}
  viewer:
    plugin: vr-viewer
    inputs: {images: stack, depth: depth}
    params: {title: "HCI antinous: click to refocus", hfov_deg: 19.85}  # 35 mm sensor, f = 100 mm
