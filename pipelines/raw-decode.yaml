# Real raw lenslet captures → views ("Raw lenslet decoding", figure "Real decodes"):
# lenslet grid estimated from the white image (the raw itself for the F01, which has none) →
# simple decode (per-camera n_views and Bayer pattern from the catalog; auto gain for the dim
# fluorescence and the over-bright letters page) → the central view against the naive
# per-lenslet average by exposure-free Tenengrad → α search per catalog ROI → PNG contact sheets
# of the views, the comparison and the refocused images, and sharpness-vs-α plots.
#   lfgraph run pipelines/raw-decode.yaml
catalog: ../data-catalog.yaml
captures: [plenoptomos-letters, napari-lf-guv, napari-lf-seaurchin,
          f01-tao-img1, f01-tao-img2, f01-tao-img3, f01-tao-img4, f01-tao-img5]
workdir: ../work/raw-decode
stages:
  grid:
    plugin: lenslet-grid
    inputs: {raw: source}
  decode:
    plugin: lenslet-decode
    inputs: {raw: source, grid: grid}
    params: {gain: auto, contact_sheet: false}   # n_views: the catalog's per-camera hint (15 / 9 for the F01)
  naive:
    plugin: lenslet-naive-compare
    inputs: {raw: source, lf: decode}
  search:
    plugin: alpha-search
    inputs: {lf: decode}
    params: {alpha: {start: -1.5, stop: 1.5, step: 0.1}}
  sheets:
    plugin: contact-sheet
    inputs: {lf: decode, compare: naive, search: search}
  plot:
    plugin: plot-sharpness
    inputs: {search: search}
