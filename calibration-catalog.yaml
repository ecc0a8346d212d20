# Calibration captures (pipelines/calibration.yaml, pipelines/depth-calibration.yaml).
# Real: the Lytro F01 checkerboard poses of ../shared/data/calib_lytro_F01_checkerboard_jaramillo (LFToolbox
# central-view thumbnails, CC BY 4.0) and the Jeon et al. checker_15cm light field. Synthetic: posed boards and
# targets rendered by the synthetic camera with exact truth (see README, 'Calibration').
metadata:
  version: 1
sources:
  f01-raw1:
    description: Lytro F01 checkerboard pose raw1 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw1__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw1}
  f01-raw2:
    description: Lytro F01 checkerboard pose raw2 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw2__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw2}
  f01-raw3:
    description: Lytro F01 checkerboard pose raw3 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw3__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw3}
  f01-raw4:
    description: Lytro F01 checkerboard pose raw4 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw4__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw4}
  f01-raw5:
    description: Lytro F01 checkerboard pose raw5 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw5__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw5}
  f01-raw6:
    description: Lytro F01 checkerboard pose raw6 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw6__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw6}
  f01-raw7:
    description: Lytro F01 checkerboard pose raw7 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw7__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw7}
  f01-raw8:
    description: Lytro F01 checkerboard pose raw8 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw8__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw8}
  f01-raw10:
    description: Lytro F01 checkerboard pose raw10 (22×19 inner corners), LFToolbox central-view thumbnail
    driver: image-file
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_F01_checkerboard_jaramillo/raw10__Decoded_Thumb.png"}
    metadata: {calibration_set: f01, lftoolbox_pose: raw10}
