# Depth calibration, pixel size and FOV (paper §3.3–§3.4, Tables 5–6, Figs. 11–14):
#   the synthetic 20–40 cm sweep (1 cm steps, f_M 18.80 mm): α per distance by the Tenengrad maximum → the fitted
#   α(z), refocusing intervals on the 0.21 grid, step-edge width and text sharpness per depth; unseen targets get
#   distance_mm from their α;
#   the real Jeon checker_15cm board as a planar target: α over a 3 × 3 grid of ROIs (a plane should give one α;
#   the spread is the camera's depth distortion, uncorrected — there are no lens coefficients for that camera);
#   the three-f_M FOV table: per Illum zoom, four board poses → corners → calibration → pixel size at 40 cm →
#   FOV (diagonal as the paper, horizontal, vertical) → yaw_step_deg for the wide VR scene.
#   Figs. 11–13 as PNGs (plot-depth-cal) and one HTML page with the sweep's tables and those figures (report).
#   lfgraph run pipelines/depth-calibration.yaml
catalog: ../calibration-catalog.yaml
workdir: ../work/depth-calibration
groups:
  rendered: {metadata: rendered}                    # the synthetic captures (raw .LFR to decode)
  sweep: {metadata: {calibration_set: depth-sweep}, kind: depth-sweep}
  unseen: {metadata: {calibration_set: unseen-targets}}
  fov: {glob: "fov-*", kind: checkerboard-poses}
  jeon: {metadata: planar_target}
  fov-940: {metadata: {calibration_set: fov-940}, kind: checkerboard-poses}
  fov-1880: {metadata: {calibration_set: fov-1880}, kind: checkerboard-poses}
  fov-2821: {metadata: {calibration_set: fov-2821}, kind: checkerboard-poses}
  report: {captures: [sweep-30cm]}                    # the capture whose page carries the sweep's report
stages:
  decode: {plugin: lenslet-decode, members_of: rendered, inputs: {raw: source}}
  jeon-search:
    plugin: alpha-search
    members_of: jeon
    inputs: {lf: source}                       # ROIs r00 … r22: the catalog's 3 × 3 grid on the board
  search:
    plugin: alpha-search
    members_of: sweep
    inputs: {lf: decode}                       # ROIs board, label, edge: the captures' ground truth
  depth-cal:
    plugin: depth-calibration
    group: sweep
    inputs: {search: search}
    params: {roi: board, edge_roi: edge, text_roi: label}
  plot-depth-cal:                             # Figs. 11a, 11b, 12, 13 → _groups/sweep/plot-depth-cal.files/*.png
    plugin: plot-depth-calibration
    group: sweep
    inputs: {depth_calibration: depth-cal}
  search-unseen:
    plugin: alpha-search
    members_of: unseen
    inputs: {lf: decode, depth_calibration: depth-cal}   # → distance_mm per ROI
  corners: {plugin: checkerboard-corners, members_of: fov, inputs: {lf: decode}}
  calibration-940: {plugin: camera-calibration, group: fov-940, inputs: {corners: corners}}
  calibration-1880: {plugin: camera-calibration, group: fov-1880, inputs: {corners: corners}}
  calibration-2821: {plugin: camera-calibration, group: fov-2821, inputs: {corners: corners}}
  fov-940:
    plugin: pixel-size-fov
    group: fov-940
    inputs: {corners: corners, calibration: calibration-940}
    params: {frame_size: [625, 434]}
  fov-1880:
    plugin: pixel-size-fov
    group: fov-1880
    inputs: {corners: corners, calibration: calibration-1880}
    params: {frame_size: [625, 434]}
  fov-2821:
    plugin: pixel-size-fov
    group: fov-2821
    inputs: {corners: corners, calibration: calibration-2821}
    params: {frame_size: [625, 434]}
  report:                                     # the depth-calibration tables and Figs. 11–13 (paper §3.3)
    plugin: html-report
    members_of: report
    inputs: {depth_calibration: depth-cal, figures: plot-depth-cal}
    params: {title: "Depth calibration (paper §3.3, Figs. 11–13)"}
