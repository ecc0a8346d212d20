# Camera calibration (paper §3.1, Tables 1–3):
#   (b) the real Lytro F01 checkerboard poses: corners on the central view → Zhang's calibration →
#       per-pose distance and tilt against the LFToolbox v0.5.1 result in CalInfo.json.
#   lfgraph run pipelines/calibration.yaml
catalog: ../calibration-catalog.yaml
workdir: ../work/calibration
groups:
  f01: {metadata: {calibration_set: f01}, kind: checkerboard-poses}
stages:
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
