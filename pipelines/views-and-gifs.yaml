# What `lfgraph decode IMG.LFR --white WHITES --out OUT --gif --refocus sweep` runs, as a pipeline
# (on the embedded synthetic Illum capture): lenslet grid → decode → every view as PNG
# (view_RR_CC.png), a focal stack over the sweep α = −2:0.2:2 with one PNG per α, and the
# refocus-sweep and wiggle GIFs.
catalog: ../data-catalog.yaml
captures: [synthetic-illum]
workdir: ../work/views-and-gifs
stages:
  grid:
    plugin: lenslet-grid
    inputs: {raw: source}
  decode:
    plugin: lenslet-decode
    inputs: {raw: source, grid: grid}
  views:
    plugin: export-views
    inputs: {lf: decode}
    params: {format: png}
  stack:
    plugin: focal-stack
    inputs: {lf: decode}
    params: {alpha: {start: -2.0, stop: 2.0, step: 0.2}}
  refocused:
    plugin: export-png
    inputs: {images: stack}
    params: {variables: [focal_stack]}
  gif:
    plugin: export-gif
    inputs: {stack: stack, lf: decode}
