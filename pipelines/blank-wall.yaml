# No confident α from no information: the poster is textured (its α is found), the blank wall
# is not — alpha-search reports `blank-wall: no alpha — ambiguous: …` (α = NaN, status and reason
# in the store, a warning naming capture and ROI) instead of the first grid value.
catalog: ../data-catalog.yaml
captures: [scene-blank-wall]
workdir: ../work/blank-wall
stages:
  search:
    plugin: alpha-search
    inputs: {lf: source}
    params: {alpha: {start: -2, stop: 2, step: 0.21}}
  biqa:
    plugin: biqa
    inputs: {images: search}
