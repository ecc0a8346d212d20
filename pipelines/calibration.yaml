# Camera calibration (paper §3.1, Tables 1–3):
#   (a) 12 synthetic checkerboard poses, 20–80 cm, tilts ≤ 30°, a main lens with known k1, k2: full-sensor raw
#       Illum captures → decode (true lenslet grid) → corners on the full central view → Zhang's calibration →
#       the figures against the closed-form truth, each with its target (vs-truth: fx, fy ≤ 1 %, principal
#       point ≤ 2 px, k1 ≤ 10 %, RMS ≤ 0.3 px — the benchmark's);
#   (b) the real Lytro F01 checkerboard poses: corners on the central view → Zhang's calibration →
#       per-pose distance and tilt against the LFToolbox v0.5.1 result in CalInfo.json.
#   lfgraph run pipelines/calibration.yaml
catalog: ../calibration-catalog.yaml
workdir: ../work/calibration
groups:
  synthetic: {metadata: {calibration_set: synthetic}, kind: checkerboard-poses}
  f01: {metadata: {calibration_set: f01}, kind: checkerboard-poses}
  table3: {captures: [calib-pose-03]}   # the board at 30 cm (Table 3)
stages:
  decode:
    plugin: lenslet-decode
    members_of: synthetic
    inputs: {raw: source}
    params: {n_views: 3}        # calibration reads the central view alone (the same pixels as with 15 views)
  corners:
    plugin: checkerboard-corners
    members_of: synthetic
    inputs: {lf: decode}        # pattern and square size: each capture's metadata `board`
  calibration:
    plugin: camera-calibration
    group: synthetic
    inputs: {corners: corners}
  vs-truth:
    plugin: calibration-vs-truth
    group: synthetic
    inputs: {calibration: calibration, truth: source}
  key-parameters:                     # Table 2, z = the farthest pose's board distance
    plugin: key-parameters
    group: synthetic
    inputs: {calibration: calibration}
  undistort:                          # Table 3: R at the nine points from the calibrated k1, k2
    plugin: distortion-correction
    members_of: table3
    inputs: {lf: decode, calibration: calibration}
  f01-corners:
    plugin: checkerboard-corners
    members_of: f01
    inputs: {lf: source}
    # 22 × 19 inner corners; the 22-corner rows run horizontally in these thumbnails and are 4.0 mm apart,
    # the 19-corner columns 4.1 mm (README, "Calibration": which spacing goes with which direction)
    params: {pattern: [22, 19], square_mm: [4.0, 4.1]}
  f01-calibration:
    plugin: camera-calibration
    group: f01
    inputs: {corners: f01-corners}
  f01-vs-lftoolbox:
    plugin: lftoolbox-pose-comparison
    group: f01
    inputs: {calibration: f01-calibration}
    params: {calinfo: "../shared/data/calib_lytro_F01_checkerboard_jaramillo/CalInfo.json"}
  report:                             # Tables 1 (calibration), 2 (key parameters), 3 (R at nine points), the truth, F01
    plugin: html-report
    members_of: table3
    inputs: {table1_calibration: calibration, truth: vs-truth, table2_key_parameters: key-parameters,
             table3_distortion: undistort, f01_calibration: f01-calibration, f01_vs_lftoolbox: f01-vs-lftoolbox}
    params: {title: "Camera calibration (paper §3.1–3.2, Tables 1–3)"}
