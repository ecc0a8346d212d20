# Calibration captures (pipelines/calibration.yaml, pipelines/depth-calibration.yaml).
# Real: the Lytro F01 checkerboard poses of ../shared/data/calib_lytro_F01_checkerboard_jaramillo (LFToolbox
# central-view thumbnails, CC BY 4.0) and the Jeon et al. checker_15cm light field. Synthetic: posed boards and
# targets rendered by the synthetic camera with exact truth (see README, 'Calibration').
metadata:
  version: 1
captures:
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

  # --- synthetic checkerboard poses (pipelines/calibration.yaml) ----------------------------------------
  # 9 × 7 squares (8 × 6 inner corners), 20–80 cm, tilts up to 30°, the main lens distorted with the paper's
  # Table 1 k1 = −0.34, k2 = 0.64; full-sensor captures (the 625 × 434 central view: on a crop the principal point
  # and k1 are weakly observable); the square grows with distance (the board spans ≈ 60 % of the view's width) and
  # offsets spread the corners over the frame. Truth: attrs ground_truth.
  calib-pose-01:
    description: Synthetic checkerboard pose 1 at 20 cm, tilt [25, 0, 5]°, 6.5 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 1
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.2, centre_m: [0.014, 0.0084],
              rotation_deg: [25, 0, 5], texture: {kind: checkerboard, feature_m: 0.0065, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 6.5}}
  calib-pose-02:
    description: Synthetic checkerboard pose 2 at 25 cm, tilt [0, 28, -4]°, 8.5 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 2
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.25, centre_m: [-0.0197, 0.0108],
              rotation_deg: [0, 28, -4], texture: {kind: checkerboard, feature_m: 0.0085, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 8.5}}
  calib-pose-03:
    description: Synthetic checkerboard pose 3 at 30 cm, tilt [-20, -15, 8]°, 10 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 3
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.3, centre_m: [0.0261, -0.0153],
              rotation_deg: [-20, -15, 8], texture: {kind: checkerboard, feature_m: 0.01, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 10}}
  calib-pose-04:
    description: Synthetic checkerboard pose 4 at 35 cm, tilt [15, 20, 0]°, 12 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 4
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.35, centre_m: [-0.0309, -0.018],
              rotation_deg: [15, 20, 0], texture: {kind: checkerboard, feature_m: 0.012, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 12}}
  calib-pose-05:
    description: Synthetic checkerboard pose 5 at 40 cm, tilt [0, 0, 0]°, 13.5 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 5
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.4, centre_m: [0, 0],
              rotation_deg: [0, 0, 0], texture: {kind: checkerboard, feature_m: 0.0135, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 13.5}}
  calib-pose-06:
    description: Synthetic checkerboard pose 6 at 45 cm, tilt [-28, 5, 3]°, 15 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 6
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.45, centre_m: [0.0435, 0.0234],
              rotation_deg: [-28, 5, 3], texture: {kind: checkerboard, feature_m: 0.015, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 15}}
  calib-pose-07:
    description: Synthetic checkerboard pose 7 at 50 cm, tilt [10, -28, -6]°, 17 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 7
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.5, centre_m: [-0.0486, 0.0261],
              rotation_deg: [10, -28, -6], texture: {kind: checkerboard, feature_m: 0.017, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 17}}
  calib-pose-08:
    description: Synthetic checkerboard pose 8 at 55 cm, tilt [20, 20, 10]°, 18.5 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 8
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.55, centre_m: [0.0536, -0.0288],
              rotation_deg: [20, 20, 10], texture: {kind: checkerboard, feature_m: 0.0185, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 18.5}}
  calib-pose-09:
    description: Synthetic checkerboard pose 9 at 60 cm, tilt [-15, 25, -8]°, 20 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 9
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.6, centre_m: [-0.0587, -0.0315],
              rotation_deg: [-15, 25, -8], texture: {kind: checkerboard, feature_m: 0.02, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 20}}
  calib-pose-10:
    description: Synthetic checkerboard pose 10 at 65 cm, tilt [30, 0, 0]°, 23 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 10
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.65, centre_m: [0, 0.0393],
              rotation_deg: [30, 0, 0], texture: {kind: checkerboard, feature_m: 0.023, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 23}}
  calib-pose-11:
    description: Synthetic checkerboard pose 11 at 70 cm, tilt [0, -30, 4]°, 24.5 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 11
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.7, centre_m: [0.074, 0],
              rotation_deg: [0, -30, 4], texture: {kind: checkerboard, feature_m: 0.0245, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 24.5}}
  calib-pose-12:
    description: Synthetic checkerboard pose 12 at 80 cm, tilt [-22, -18, 12]°, 28 mm squares
    driver: synthetic-lytro
    args:
      size: full
      true_grid: true
      ideal_lf: false
      seed: 12
      camera: {distortion: [-0.34, 0.64], supersample: 1}
      scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.8, centre_m: [-0.085, 0],
              rotation_deg: [-22, -18, 12], texture: {kind: checkerboard, feature_m: 0.028, contrast: 0.9}}]}
    metadata: {calibration_set: synthetic, board: {pattern: [8, 6], square_mm: 28}}

  # --- pixel size and FOV (pipelines/depth-calibration.yaml): per Illum zoom of Table 5, a fronto-parallel
  # board at 40 cm (fov_board) and three tilted poses calibrate the camera (the board's distance comes from the
  # calibration's extrinsics, as §3.4 says); 240 × 320-lenslet crop, the FOV scaled to the full 625 × 434 view.
  fov-940-1:
    description: f_M 9.40mm board at 40 cm, tilt [0, 0, 0]°, 20.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 101,
           camera: {focal_preset: 9.40mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.4, centre_m: [0.0, 0.0],
                   rotation_deg: [0, 0, 0], texture: {kind: checkerboard, feature_m: 0.0205, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-940, board: {pattern: [8, 6], square_mm: 20.5}, fov_board: true}
  fov-940-2:
    description: f_M 9.40mm board at 32 cm, tilt [25, -12, 4]°, 16.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 102,
           camera: {focal_preset: 9.40mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.32, centre_m: [0.0212, 0.0069],
                   rotation_deg: [25, -12, 4], texture: {kind: checkerboard, feature_m: 0.0165, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-940, board: {pattern: [8, 6], square_mm: 16.5}}
  fov-940-3:
    description: f_M 9.40mm board at 46 cm, tilt [-14, 26, -5]°, 23.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 103,
           camera: {focal_preset: 9.40mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.46, centre_m: [-0.0307, -0.01],
                   rotation_deg: [-14, 26, -5], texture: {kind: checkerboard, feature_m: 0.0235, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-940, board: {pattern: [8, 6], square_mm: 23.5}}
  fov-940-4:
    description: f_M 9.40mm board at 55 cm, tilt [22, 20, 8]°, 28.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 104,
           camera: {focal_preset: 9.40mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.55, centre_m: [0.0184, -0.0191],
                   rotation_deg: [22, 20, 8], texture: {kind: checkerboard, feature_m: 0.0285, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-940, board: {pattern: [8, 6], square_mm: 28.5}}
  fov-1880-1:
    description: f_M 18.80mm board at 40 cm, tilt [0, 0, 0]°, 10 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 101,
           camera: {focal_preset: 18.80mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.4, centre_m: [0.0, 0.0],
                   rotation_deg: [0, 0, 0], texture: {kind: checkerboard, feature_m: 0.01, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-1880, board: {pattern: [8, 6], square_mm: 10.0}, fov_board: true}
  fov-1880-2:
    description: f_M 18.80mm board at 32 cm, tilt [25, -12, 4]°, 8 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 102,
           camera: {focal_preset: 18.80mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.32, centre_m: [0.0103, 0.0033],
                   rotation_deg: [25, -12, 4], texture: {kind: checkerboard, feature_m: 0.008, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-1880, board: {pattern: [8, 6], square_mm: 8.0}}
  fov-1880-3:
    description: f_M 18.80mm board at 46 cm, tilt [-14, 26, -5]°, 11.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 103,
           camera: {focal_preset: 18.80mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.46, centre_m: [-0.015, -0.0049],
                   rotation_deg: [-14, 26, -5], texture: {kind: checkerboard, feature_m: 0.0115, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-1880, board: {pattern: [8, 6], square_mm: 11.5}}
  fov-1880-4:
    description: f_M 18.80mm board at 55 cm, tilt [22, 20, 8]°, 14 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 104,
           camera: {focal_preset: 18.80mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.55, centre_m: [0.0091, -0.0094],
                   rotation_deg: [22, 20, 8], texture: {kind: checkerboard, feature_m: 0.014, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-1880, board: {pattern: [8, 6], square_mm: 14.0}}
  fov-2821-1:
    description: f_M 28.21mm board at 40 cm, tilt [0, 0, 0]°, 6.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 101,
           camera: {focal_preset: 28.21mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.4, centre_m: [0.0, 0.0],
                   rotation_deg: [0, 0, 0], texture: {kind: checkerboard, feature_m: 0.0065, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-2821, board: {pattern: [8, 6], square_mm: 6.5}, fov_board: true}
  fov-2821-2:
    description: f_M 28.21mm board at 32 cm, tilt [25, -12, 4]°, 5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 102,
           camera: {focal_preset: 28.21mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.32, centre_m: [0.0066, 0.0022],
                   rotation_deg: [25, -12, 4], texture: {kind: checkerboard, feature_m: 0.005, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-2821, board: {pattern: [8, 6], square_mm: 5.0}}
  fov-2821-3:
    description: f_M 28.21mm board at 46 cm, tilt [-14, 26, -5]°, 7.5 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 103,
           camera: {focal_preset: 28.21mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.46, centre_m: [-0.0098, -0.0032],
                   rotation_deg: [-14, 26, -5], texture: {kind: checkerboard, feature_m: 0.0075, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-2821, board: {pattern: [8, 6], square_mm: 7.5}}
  fov-2821-4:
    description: f_M 28.21mm board at 55 cm, tilt [22, 20, 8]°, 9 mm squares
    driver: synthetic-lytro
    args: {size: [240, 320], true_grid: true, ideal_lf: false, seed: 104,
           camera: {focal_preset: 28.21mm, distortion: [-0.1, 0.05], supersample: 1},
           scene: {background: {distance_m: 1.5}, objects: [{name: board, distance_m: 0.55, centre_m: [0.0059, -0.0062],
                   rotation_deg: [22, 20, 8], texture: {kind: checkerboard, feature_m: 0.009, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: fov-2821, board: {pattern: [8, 6], square_mm: 9.0}}

  # --- depth sweep (pipelines/depth-calibration.yaml): f_M 18.80 mm, focus 25 cm; a checkerboard target, a
  # text label and a black/white step edge side by side on one plane at 20, 21, …, 40 cm (200 × 280-lenslet crop).
  # Then unseen text targets at distances between the sweep's, for the distance-from-α check.
  sweep-20cm:
    description: Depth sweep at 20 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 20,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.2, centre_m: [-0.01169, 0.0], texture: {kind: checkerboard, feature_m: 0.00238, contrast: 0.9}},
             {name: label, distance_m: 0.2, centre_m: [0.01536, -0.00801], size_m: [0.01836, 0.01202], texture: {kind: text, seed: 20}},
             {name: edge, distance_m: 0.2, centre_m: [0.01536, 0.00868], size_m: [0.01836, 0.00935], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 200}
  sweep-21cm:
    description: Depth sweep at 21 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 21,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.21, centre_m: [-0.01233, 0.0], texture: {kind: checkerboard, feature_m: 0.00252, contrast: 0.9}},
             {name: label, distance_m: 0.21, centre_m: [0.01621, -0.00846], size_m: [0.01938, 0.01268], texture: {kind: text, seed: 21}},
             {name: edge, distance_m: 0.21, centre_m: [0.01621, 0.00916], size_m: [0.01938, 0.00986], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 210}
  sweep-22cm:
    description: Depth sweep at 22 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 22,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.22, centre_m: [-0.01298, 0.0], texture: {kind: checkerboard, feature_m: 0.00265, contrast: 0.9}},
             {name: label, distance_m: 0.22, centre_m: [0.01705, -0.0089], size_m: [0.02039, 0.01335], texture: {kind: text, seed: 22}},
             {name: edge, distance_m: 0.22, centre_m: [0.01705, 0.00964], size_m: [0.02039, 0.01038], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 220}
  sweep-23cm:
    description: Depth sweep at 23 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 23,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.23, centre_m: [-0.01362, 0.0], texture: {kind: checkerboard, feature_m: 0.00278, contrast: 0.9}},
             {name: label, distance_m: 0.23, centre_m: [0.0179, -0.00934], size_m: [0.0214, 0.01401], texture: {kind: text, seed: 23}},
             {name: edge, distance_m: 0.23, centre_m: [0.0179, 0.01012], size_m: [0.0214, 0.0109], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 230}
  sweep-24cm:
    description: Depth sweep at 24 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 24,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.24, centre_m: [-0.01427, 0.0], texture: {kind: checkerboard, feature_m: 0.00291, contrast: 0.9}},
             {name: label, distance_m: 0.24, centre_m: [0.01875, -0.00978], size_m: [0.02242, 0.01467], texture: {kind: text, seed: 24}},
             {name: edge, distance_m: 0.24, centre_m: [0.01875, 0.0106], size_m: [0.02242, 0.01141], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 240}
  sweep-25cm:
    description: Depth sweep at 25 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 25,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.25, centre_m: [-0.01491, 0.0], texture: {kind: checkerboard, feature_m: 0.00304, contrast: 0.9}},
             {name: label, distance_m: 0.25, centre_m: [0.0196, -0.01022], size_m: [0.02343, 0.01534], texture: {kind: text, seed: 25}},
             {name: edge, distance_m: 0.25, centre_m: [0.0196, 0.01108], size_m: [0.02343, 0.01193], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 250}
  sweep-26cm:
    description: Depth sweep at 26 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 26,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.26, centre_m: [-0.01556, 0.0], texture: {kind: checkerboard, feature_m: 0.00317, contrast: 0.9}},
             {name: label, distance_m: 0.26, centre_m: [0.02044, -0.01067], size_m: [0.02444, 0.016], texture: {kind: text, seed: 26}},
             {name: edge, distance_m: 0.26, centre_m: [0.02044, 0.01156], size_m: [0.02444, 0.01244], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 260}
  sweep-27cm:
    description: Depth sweep at 27 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 27,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.27, centre_m: [-0.0162, 0.0], texture: {kind: checkerboard, feature_m: 0.00331, contrast: 0.9}},
             {name: label, distance_m: 0.27, centre_m: [0.02129, -0.01111], size_m: [0.02546, 0.01666], texture: {kind: text, seed: 27}},
             {name: edge, distance_m: 0.27, centre_m: [0.02129, 0.01203], size_m: [0.02546, 0.01296], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 270}
  sweep-28cm:
    description: Depth sweep at 28 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 28,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.28, centre_m: [-0.01684, 0.0], texture: {kind: checkerboard, feature_m: 0.00344, contrast: 0.9}},
             {name: label, distance_m: 0.28, centre_m: [0.02214, -0.01155], size_m: [0.02647, 0.01733], texture: {kind: text, seed: 28}},
             {name: edge, distance_m: 0.28, centre_m: [0.02214, 0.01251], size_m: [0.02647, 0.01348], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 280}
  sweep-29cm:
    description: Depth sweep at 29 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 29,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.29, centre_m: [-0.01749, 0.0], texture: {kind: checkerboard, feature_m: 0.00357, contrast: 0.9}},
             {name: label, distance_m: 0.29, centre_m: [0.02299, -0.01199], size_m: [0.02748, 0.01799], texture: {kind: text, seed: 29}},
             {name: edge, distance_m: 0.29, centre_m: [0.02299, 0.01299], size_m: [0.02748, 0.01399], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 290}
  sweep-30cm:
    description: Depth sweep at 30 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 30,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.3, centre_m: [-0.01813, 0.0], texture: {kind: checkerboard, feature_m: 0.0037, contrast: 0.9}},
             {name: label, distance_m: 0.3, centre_m: [0.02383, -0.01244], size_m: [0.0285, 0.01865], texture: {kind: text, seed: 30}},
             {name: edge, distance_m: 0.3, centre_m: [0.02383, 0.01347], size_m: [0.0285, 0.01451], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 300}
  sweep-31cm:
    description: Depth sweep at 31 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 31,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.31, centre_m: [-0.01878, 0.0], texture: {kind: checkerboard, feature_m: 0.00383, contrast: 0.9}},
             {name: label, distance_m: 0.31, centre_m: [0.02468, -0.01288], size_m: [0.02951, 0.01932], texture: {kind: text, seed: 31}},
             {name: edge, distance_m: 0.31, centre_m: [0.02468, 0.01395], size_m: [0.02951, 0.01502], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 310}
  sweep-32cm:
    description: Depth sweep at 32 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 32,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.32, centre_m: [-0.01942, 0.0], texture: {kind: checkerboard, feature_m: 0.00396, contrast: 0.9}},
             {name: label, distance_m: 0.32, centre_m: [0.02553, -0.01332], size_m: [0.03052, 0.01998], texture: {kind: text, seed: 32}},
             {name: edge, distance_m: 0.32, centre_m: [0.02553, 0.01443], size_m: [0.03052, 0.01554], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 320}
  sweep-33cm:
    description: Depth sweep at 33 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 33,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.33, centre_m: [-0.02007, 0.0], texture: {kind: checkerboard, feature_m: 0.0041, contrast: 0.9}},
             {name: label, distance_m: 0.33, centre_m: [0.02638, -0.01376], size_m: [0.03154, 0.02064], texture: {kind: text, seed: 33}},
             {name: edge, distance_m: 0.33, centre_m: [0.02638, 0.01491], size_m: [0.03154, 0.01606], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 330}
  sweep-34cm:
    description: Depth sweep at 34 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 34,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.34, centre_m: [-0.02071, 0.0], texture: {kind: checkerboard, feature_m: 0.00423, contrast: 0.9}},
             {name: label, distance_m: 0.34, centre_m: [0.02722, -0.0142], size_m: [0.03255, 0.02131], texture: {kind: text, seed: 34}},
             {name: edge, distance_m: 0.34, centre_m: [0.02722, 0.01539], size_m: [0.03255, 0.01657], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 340}
  sweep-35cm:
    description: Depth sweep at 35 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 35,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.35, centre_m: [-0.02136, 0.0], texture: {kind: checkerboard, feature_m: 0.00436, contrast: 0.9}},
             {name: label, distance_m: 0.35, centre_m: [0.02807, -0.01465], size_m: [0.03356, 0.02197], texture: {kind: text, seed: 35}},
             {name: edge, distance_m: 0.35, centre_m: [0.02807, 0.01587], size_m: [0.03356, 0.01709], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 350}
  sweep-36cm:
    description: Depth sweep at 36 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 36,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.36, centre_m: [-0.022, 0.0], texture: {kind: checkerboard, feature_m: 0.00449, contrast: 0.9}},
             {name: label, distance_m: 0.36, centre_m: [0.02892, -0.01509], size_m: [0.03458, 0.02263], texture: {kind: text, seed: 36}},
             {name: edge, distance_m: 0.36, centre_m: [0.02892, 0.01635], size_m: [0.03458, 0.0176], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 360}
  sweep-37cm:
    description: Depth sweep at 37 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 37,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.37, centre_m: [-0.02265, 0.0], texture: {kind: checkerboard, feature_m: 0.00462, contrast: 0.9}},
             {name: label, distance_m: 0.37, centre_m: [0.02977, -0.01553], size_m: [0.03559, 0.0233], texture: {kind: text, seed: 37}},
             {name: edge, distance_m: 0.37, centre_m: [0.02977, 0.01683], size_m: [0.03559, 0.01812], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 370}
  sweep-38cm:
    description: Depth sweep at 38 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 38,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.38, centre_m: [-0.02329, 0.0], texture: {kind: checkerboard, feature_m: 0.00475, contrast: 0.9}},
             {name: label, distance_m: 0.38, centre_m: [0.03061, -0.01597], size_m: [0.0366, 0.02396], texture: {kind: text, seed: 38}},
             {name: edge, distance_m: 0.38, centre_m: [0.03061, 0.0173], size_m: [0.0366, 0.01864], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 380}
  sweep-39cm:
    description: Depth sweep at 39 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 39,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.39, centre_m: [-0.02394, 0.0], texture: {kind: checkerboard, feature_m: 0.00489, contrast: 0.9}},
             {name: label, distance_m: 0.39, centre_m: [0.03146, -0.01642], size_m: [0.03762, 0.02462], texture: {kind: text, seed: 39}},
             {name: edge, distance_m: 0.39, centre_m: [0.03146, 0.01778], size_m: [0.03762, 0.01915], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 390}
  sweep-40cm:
    description: Depth sweep at 40 cm — board, text label and step edge on one plane
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 40,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: board, distance_m: 0.4, centre_m: [-0.02458, 0.0], texture: {kind: checkerboard, feature_m: 0.00502, contrast: 0.9}},
             {name: label, distance_m: 0.4, centre_m: [0.03231, -0.01686], size_m: [0.03863, 0.02529], texture: {kind: text, seed: 40}},
             {name: edge, distance_m: 0.4, centre_m: [0.03231, 0.01826], size_m: [0.03863, 0.01967], texture: {kind: edge, contrast: 0.9}}]}}
    metadata: {rendered: true, calibration_set: depth-sweep, distance_mm: 400}
  target-215mm:
    description: Unseen text target at 215 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 501,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.215, centre_m: [0.00181, 0.0009], size_m: [0.02892, 0.01988], texture: {kind: text, seed: 41}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 215}
  target-243mm:
    description: Unseen text target at 243 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 502,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.243, centre_m: [0.00207, 0.00103], size_m: [0.03305, 0.02272], texture: {kind: noise, seed: 42}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 243}
  target-268mm:
    description: Unseen text target at 268 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 503,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.268, centre_m: [0.0023, 0.00115], size_m: [0.03673, 0.02525], texture: {kind: text, seed: 43}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 268}
  target-292mm:
    description: Unseen text target at 292 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 504,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.292, centre_m: [0.00252, 0.00126], size_m: [0.04027, 0.02769], texture: {kind: noise, seed: 44}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 292}
  target-316mm:
    description: Unseen text target at 316 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 505,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.316, centre_m: [0.00274, 0.00137], size_m: [0.04381, 0.03012], texture: {kind: text, seed: 45}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 316}
  target-344mm:
    description: Unseen text target at 344 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 506,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.344, centre_m: [0.003, 0.0015], size_m: [0.04794, 0.03296], texture: {kind: noise, seed: 46}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 344}
  target-379mm:
    description: Unseen text target at 379 mm (distance from α via the depth calibration)
    driver: synthetic-lytro
    args: {size: [200, 280], true_grid: true, ideal_lf: false, seed: 507,
           scene: {background: {distance_m: 1.2}, objects: [
             {name: target, distance_m: 0.379, centre_m: [0.00332, 0.00166], size_m: [0.0531, 0.0365], texture: {kind: text, seed: 47}}]}}
    metadata: {rendered: true, calibration_set: unseen-targets, distance_mm: 379}

  # --- real planar target: Jeon et al.'s checker_15cm Lytro light field (7 × 7 views of 328 × 328; academic use) -------
  jeon-checker-15cm:
    description: Real Lytro checkerboard light field, roughly fronto-parallel, folder name says 15 cm (Jeon et al. 2015)
    driver: view-folder
    args: {path: "{{ CATALOG_DIR }}/../shared/data/calib_lytro_checker_15cm_jeon2015", pattern: "view_{row}_{col}.png",
           views: [7, 7], index_base: 1}
    metadata:
      planar_target: true
      rois: {r00: [20, 100, 20, 100], r01: [20, 100, 124, 204], r02: [20, 100, 228, 308],
             r10: [124, 204, 20, 100], r11: [124, 204, 124, 204], r12: [124, 204, 228, 308],
             r20: [228, 308, 20, 100], r21: [228, 308, 124, 204], r22: [228, 308, 228, 308]}
