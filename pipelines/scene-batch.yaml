# Four layered synthetic scenes in one Dask graph: focal stack, α search per object,
# PNG export and sharpness plots. Run with --workers 2 for a LocalCluster.
catalog: ../data-catalog.yaml
captures: [synthetic-scene, synthetic-scene-1, synthetic-scene-2, synthetic-scene-3]
workdir: ../work/scene-batch
stages:
  stack:
    plugin: focal-stack
    inputs: {lf: source}
    params: {alpha: {start: -2, stop: 2, step: 0.21}}
  search:
    plugin: alpha-search
    inputs: {lf: source}
    params: {alpha: {start: -2, stop: 2, step: 0.21}}
  biqa:
    plugin: biqa
    inputs: {images: search}
  png:
    plugin: export-png
    inputs: {images: search}
  plot:
    plugin: plot-sharpness
    inputs: {search: search}
