# Accuracy on real data: the HCI 4D 'antinous' scene (9×9 views, float ground-truth disparity).
# α search over 12 ROIs of near-constant disparity; the summary prints each ROI's α against
# the ground truth −d (mean over the ROI). The paper's α step 0.21 over the scene's range.
catalog: ../data-catalog.yaml
captures: [hci-antinous]
workdir: ../work/hci-antinous
stages:
  orientation:        # warns when the views are loaded the wrong way round (u must move the image in y)
    plugin: check-orientation
    inputs: {lf: source}
  search:
    plugin: alpha-search
    inputs: {lf: source}
    params: {alpha: {start: -2.8, stop: 3.3, step: 0.21}}
  biqa:
    plugin: biqa
    inputs: {images: search}
  plot:
    plugin: plot-sharpness
    inputs: {search: search}
  report:
    plugin: html-report
    inputs: {search: search, biqa: biqa}
    params: {title: "HCI antinous: α search against ground truth"}
