name: lfgraph
display_name: lfgraph light fields
contributions:
  commands:
    - id: lfgraph.get_reader
      python_name: lfgraph_plugins.napari.reader:get_reader
      title: Open lfgraph stores, workdirs and raw captures
    - id: lfgraph.sample_synthetic
      python_name: lfgraph_plugins.napari.sample:synthetic_capture
      title: The demo's synthetic Illum capture
    - id: lfgraph.refocus_widget
      python_name: lfgraph_plugins.napari.widget:RefocusWidget
      title: Refocus
  readers:
    - command: lfgraph.get_reader
      accepts_directories: true
      filename_patterns: ["*.zarr", "*.lfr", "*.LFR", "*.lfp", "*.LFP", "*"]
  sample_data:
    - key: synthetic-illum
      display_name: Synthetic Illum capture (lfgraph demo)
      command: lfgraph.sample_synthetic
  widgets:
    - command: lfgraph.refocus_widget
      display_name: Refocus
