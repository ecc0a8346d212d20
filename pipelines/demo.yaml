# The embedded default: a synthetic Lytro Illum raw capture (LFR + white image, written by the
# project's own physically based camera) → lenslet grid from the white image → decode to
# 15×15 views → drop the border views (13×13) → focal stack α = −2:0.21:2 → α search per object
# → PNGs of the depth-reconstructed images (labelled capture, ROI, α), sharpness-vs-α plots and an
# offline HTML report (report.files/report.html).
catalog: ../data-catalog.yaml
captures: [synthetic-illum]
workdir: ../work/demo
stages:
  grid:
    plugin: lenslet-grid
    inputs: {raw: source}
  decode:
    plugin: lenslet-decode
    inputs: {raw: source, grid: grid}
  views:
    plugin: select-views
    inputs: {lf: decode}
    params: {u: [-6, 6], v: [-6, 6]}
  stack:
    plugin: focal-stack
    inputs: {lf: views}
    params: {alpha: {start: -2, stop: 2, step: 0.21}}
  search:
    plugin: alpha-search
    inputs: {lf: views}
    params: {alpha: {start: -2, stop: 2, step: 0.21}}
  png:
    plugin: export-png
    inputs: {images: search}
    params: {label: true}   # a caption strip above each image: capture, ROI, α
  plot:
    plugin: plot-sharpness
    inputs: {search: search}
  biqa:
    plugin: biqa
    inputs: {images: search}
  report:
    plugin: html-report
    inputs: {lf: views, search: search, biqa: biqa}
    params: {title: "lfgraph demo: synthetic Illum capture"}
