# The paper's VR scene (§4–5, Fig. 17): three synthetic Illum captures (the full sensor) turned
# −20° / 0° / +20° about the vertical axis, nine objects at 20 / 25 / 30 cm in the three
# directions before a backdrop at 44 cm; α −1.2 … 1.4 covers them all. The wide scene is ≈ 2.2
# views wide (1,368 × 435 px).
# Per capture: decode → vignetting correction → focal stack → per-object α and depth map; then
# the group stage estimates the yaw between neighbours from the central views and merges every
# depth image on one cylinder; the viewer shows the wide scene (click to refocus, Enter VR).
catalog: ../data-catalog.yaml
workdir: ../work/vr-scene
groups:
  directions: {captures: [vr-scene-left, vr-scene-centre, vr-scene-right], kind: yaw-sweep}
  front: {captures: [vr-scene-centre]}   # the one capture folder the wide scene's viewer is written to
stages:
  grid: {plugin: lenslet-grid, inputs: {raw: source}}
  decode: {plugin: lenslet-decode, inputs: {raw: source, grid: grid}}
  correction:
    plugin: vignetting-correction
    inputs: {lf: decode}
    params: {drop_border: 1}
  stack:
    plugin: focal-stack
    inputs: {lf: correction}
    params: {alpha: {start: -1.2, stop: 1.4, step: 0.1}}
  search:
    plugin: alpha-search
    inputs: {lf: correction}
    params: {alpha: {start: -1.2, stop: 1.4, step: 0.1}}
  depth: {plugin: depth-map, inputs: {lf: correction, stack: stack}}
  wide:
    plugin: wide-scene
    group: directions
    inputs: {stack: stack, views: correction, search: search, depth: depth}
  viewer:
    plugin: vr-viewer
    members_of: front
    inputs: {images: wide, depth: wide}
    params: {title: "VR scene: three directions, click to refocus"}
