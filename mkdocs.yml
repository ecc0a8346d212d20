# The documentation site: `mkdocs serve` to read it locally, `mkdocs build --strict` as CI does.
# Every page under docs/ must be listed in `nav:` (an omitted page fails the strict build).
# Pages under reference/ are generated at build time by docs/hooks/reference.py: never write them.
site_name: lfgraph
site_description: A batch engine for plenoptic (light-field) captures, the method of Khan et al. 2025 as pluggy stages over xarray/zarr, run as one Dask graph.
docs_dir: docs
strict: true
theme:
  name: material
  font: false   # system fonts: the site makes no request to a font service
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
extra_css:
  - stylesheets/extra.css
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: [docs/tutorial]
      check_paths: true
hooks:
  - docs/hooks/reference.py
  - docs/hooks/layers.py
exclude_docs: |
  hooks/
  tutorial/
  __pycache__/
validation:
  omitted_files: warn
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - guide/index.md
      - Pipelines and runs: guide/pipelines.md
      - Catalogs and readers: guide/catalogs.md
      - Shipped pipelines: guide/shipped-pipelines.md
      - "lfgraph decode": guide/decode.md
      - xarray backend and lfgraph.open: guide/xarray.md
      - Notebooks (the ds.lf accessor): guide/notebooks.md
      - napari plugin: guide/napari.md
      - Stores: guide/stores.md
      - "A workdir at a glance: lfgraph inspect": guide/inspect.md
      - Workdirs on object storage (S3): guide/object-storage.md
      - "Clusters with object storage: jobqueue, Kubernetes, Coiled": guide/deployment.md
      - Faults and hostile input: guide/robustness.md
      - "Reliability: bad evidence refused": guide/reliability.md
      - Groups: guide/groups.md
      - HTML report: guide/report.md
      - Depth maps: guide/depth.md
      - Viewer and VR: guide/viewer.md
      - Wide scene (three directions): guide/wide-scene.md
      - Raw lenslet captures: guide/raw-decode.md
      - Calibration pipeline report: guide/calibration.md
      - "Performance: the per-node profile": guide/performance.md
  - Reproducing the paper: paper.md
  - Calibration: calibration.md
  - Conventions: conventions.md
  - Plugin tutorial: tutorial.md
  - Architecture: architecture.md
  - Reference:
      - Command line: reference/cli.md
      - Stages: reference/stages.md
      - Readers: reference/readers.md
      - Recipes: reference/recipes.md
  - Benchmarks:
      - benchmarks/index.md
      - audit_stores: benchmarks/audit_stores.md
      - bench_alpha_search: benchmarks/bench_alpha_search.md
      - bench_baselines: benchmarks/bench_baselines.md
      - bench_batch_memory: benchmarks/bench_batch_memory.md
      - bench_calibration: benchmarks/bench_calibration.md
      - bench_capture: benchmarks/bench_capture.md
      - bench_capture_s3: benchmarks/bench_capture_s3.md
      - bench_decode: benchmarks/bench_decode.md
      - bench_decode_command: benchmarks/bench_decode_command.md
      - bench_dehaze: benchmarks/bench_dehaze.md
      - bench_depth_calibration: benchmarks/bench_depth_calibration.md
      - bench_depth_map: benchmarks/bench_depth_map.md
      - bench_distortion: benchmarks/bench_distortion.md
      - bench_first_run: benchmarks/bench_first_run.md
      - bench_focal_stack: benchmarks/bench_focal_stack.md
      - bench_lenslet: benchmarks/bench_lenslet.md
      - bench_mutation: benchmarks/bench_mutation.md
      - bench_startup: benchmarks/bench_startup.md
      - bench_s3_store: benchmarks/bench_s3_store.md
      - bench_store: benchmarks/bench_store.md
      - bench_store_verify: benchmarks/bench_store_verify.md
      - bench_synthetic_camera: benchmarks/bench_synthetic_camera.md
      - bench_vignetting: benchmarks/bench_vignetting.md
      - bench_vr_scene: benchmarks/bench_vr_scene.md
      - bench_waves: benchmarks/bench_waves.md
      - check_bit_identical: benchmarks/check_bit_identical.md
