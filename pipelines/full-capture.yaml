# One full-size synthetic Illum capture (7728×5368 raw, 15×15 views) through the paper's chain:
# decode (lenslet grid estimated from the white image once, then reused from the workdir's grid
# database for every capture with that white image) → vignetting correction (border views
# dropped, dim views gain-matched) → distortion correction → α search per object → BIQA.
# The decoded and the vignetting-corrected light fields (≈ 0.6 GB each) are intermediates: they
# are passed on in memory (`persist: false`), never written; the distortion-corrected light field
# (the calibrated result) and the α / quality figures are stored. Delete the two `persist` lines
# to keep every intermediate for exploring.
# Timed node by node in benchmarks/bench_capture.py (README "A whole capture").
catalog: ../data-catalog.yaml
captures: [synthetic-illum-full]
workdir: ../work/full-capture
stages:
  decode:
    plugin: lenslet-decode
    inputs: {raw: source}
    persist: false
  vignetting:
    plugin: vignetting-correction
    inputs: {lf: decode}
    params: {drop_border: 1, threshold: 0.97}
    persist: false
  corrected:
    plugin: distortion-correction
    inputs: {lf: vignetting}
    params: {k1: -0.02, k2: 0.004}
  search:
    plugin: alpha-search
    inputs: {lf: corrected}
  biqa:
    plugin: biqa
    inputs: {images: search}
